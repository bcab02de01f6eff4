"""The station: the one set of live objects that the viser UI and the REST API both drive.

    station = Station(load_settings())     # loads the active table, builds IK + controller
    station.start()                        # controller thread (and the job runner)
    station.controller.set_mode("teleop")  # the UI and the API call the same objects
    station.activate_table("coarse")       # NotStoppedError unless stopped and at rest
    station.close()                        # arm to a stop, jobs cancelled, thread joined

The station holds no robot logic: motion, limits and stops are the controller's, IK the
table's, training the trainer's. It owns the wiring and the station's rules (which table is
active, when it may change, who may command motion).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from app.errors import NotStoppedError, OperatorHoldsControlError
from app.jobs import JobRunner
from app.tables import TableRegistry

if TYPE_CHECKING:
    from app.settings import Settings
    from emma.ik import TableIK
    from emma.model import Model
    from emma.table import Table

AT_REST_DEG_S = 0.01
"""Largest joint speed (deg/s) that still counts as "at rest" for activating a table."""


@dataclass(frozen=True)
class ActiveTable:
    """The table the controller's IK uses now: its name, the loaded table and its IK."""

    name: str
    table: Table
    ik: TableIK


TableListener = Callable[[ActiveTable], None]


class Station:
    """Model, controller, tables and jobs of one station process.

    settings: the station's settings (ports are not used here, only by `emma serve`).
    model: the robot and tank (default: `emma.default_model()`).
    clock: the controller's clock (default: the real clock; tests pass a FakeClock).
    """

    def __init__(
        self, settings: Settings, *, model: Model | None = None, clock: Any | None = None
    ) -> None:
        from emma import default_model
        from emma.controller import Controller

        self.settings = settings
        self.model = model if model is not None else default_model()
        self.tables = TableRegistry(
            self.model, committed_dir=settings.tables_dir, trained_dir=settings.data_tables_dir
        )
        self._lock = threading.RLock()
        self._listeners: list[TableListener] = []
        self._active = self._load_active(settings.table)
        options: dict[str, Any] = {"rate_hz": settings.rate_hz}
        if clock is not None:
            options["clock"] = clock
        self.controller = Controller(self.model, self._active.ik, **options)
        self.jobs = JobRunner(settings, model=self.model, tables=self.tables)
        self._started = False
        self._closed = False

    # ------------------------------------------------------------------ life cycle

    def start(self) -> None:
        """Start the controller thread. Idempotent."""
        with self._lock:
            if not self._started:
                self.controller.start()
                self._started = True

    def close(self, *, stop_timeout_s: float = 10.0) -> None:
        """Bring the arm to a stop, cancel every job (recorded as cancelled), join threads."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        try:
            if self._started:
                self.controller.set_mode("stopped")
                self.wait_until_at_rest(timeout_s=stop_timeout_s)
        finally:
            if self._started:
                self.controller.stop()
            self.jobs.close()

    def __enter__(self) -> Station:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ tables

    @property
    def active_table(self) -> ActiveTable:
        """The table in use now (name, table, IK)."""
        with self._lock:
            return self._active

    def activate_table(self, name: str) -> ActiveTable:
        """Make table `name` the controller's IK table.

        Raises `NotStoppedError` unless the controller is in mode `stopped` and the arm is at
        rest (the new table may map the target to another configuration, so switching
        tables under motion could make the arm jump); `InvalidTableNameError`,
        `UnknownTableError`, `emma.TableError` for names and files that cannot be used.
        """
        with self._lock:
            self.require_stopped("activating a table")
            active = self._load_active(name)
            self.require_stopped("activating a table")
            self.controller.set_ik(active.ik)
            self._active = active
            listeners = list(self._listeners)
        for listener in listeners:
            listener(active)
        return active

    def subscribe_table(self, listener: TableListener) -> Callable[[], None]:
        """Call `listener(active)` after each table activation; returns `unsubscribe`."""
        with self._lock:
            self._listeners.append(listener)

        def unsubscribe() -> None:
            with self._lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return unsubscribe

    def _load_active(self, name: str) -> ActiveTable:
        from emma.ik import TableIK

        table = self.tables.load(name)
        return ActiveTable(name=name, table=table, ik=TableIK(self.model, table))

    # ------------------------------------------------------------------ rules

    def is_at_rest(self) -> bool:
        """Every measured and commanded joint speed below `AT_REST_DEG_S`."""
        state = self.controller.state
        speeds = [
            np.asarray(getattr(state, name)) for name in _VELOCITY_FIELDS if hasattr(state, name)
        ]
        limit = np.radians(AT_REST_DEG_S)
        return all(float(np.max(np.abs(v))) <= limit for v in speeds if v.size)

    def require_stopped(self, action: str) -> None:
        """Raise `NotStoppedError` unless mode is `stopped` and the arm at rest."""
        mode = str(self.controller.state.mode)
        if mode != "stopped":
            raise NotStoppedError(
                f"{action} needs the arm stopped: the mode is {mode!r}; set the mode to "
                "'stopped' (PUT /api/v1/mode) and wait for the arm to come to rest"
            )
        if not self.is_at_rest():
            raise NotStoppedError(
                f"{action} needs the arm at rest: it is still slowing down; try again in a moment"
            )

    def require_rest_control(self) -> None:
        """Raise `OperatorHoldsControlError` while a browser operator holds control.

        REST motion commands call this first; the e-stop never does.
        """
        holder = self.controller.operator
        if holder is not None:
            raise OperatorHoldsControlError(
                f"a browser operator ({holder}) holds control; REST motion commands are "
                "refused until they release it (the e-stop is always accepted)"
            )

    def wait_until_at_rest(self, *, timeout_s: float) -> bool:
        """Poll until the arm is at rest or `timeout_s` passes; True when at rest."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.is_at_rest():
                return True
            time.sleep(0.02)
        return self.is_at_rest()


_VELOCITY_FIELDS = ("dq", "dq_measured", "dq_commanded")
