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

import math
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from app.errors import NotStoppedError, OperatorHoldsControlError
from app.jobs import JobRunner
from app.listeners import Listeners
from app.tables import TableRegistry
from emma.controller import CommandError, Controller, ControllerSettings, ControllerState
from emma.errors import EmmaError, JointLimitError
from emma.ik import TableIK
from emma.model import INDEPENDENT_JOINT_NAMES

if TYPE_CHECKING:
    from app.settings import Settings
    from emma.clock import Clock
    from emma.model import Model
    from emma.table import Table


SWITCH_INTERVAL_S = 0.0005
"""The interpreter's thread switch interval while a station runs (see `Station.start`)."""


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
        self, settings: Settings, *, model: Model | None = None, clock: Clock | None = None
    ) -> None:
        from emma import default_model

        self.settings = settings
        self.model = model if model is not None else default_model()
        self.tables = TableRegistry(
            self.model, committed_dir=settings.tables_dir, trained_dir=settings.data_tables_dir
        )
        self._lock = threading.RLock()
        self._listeners: Listeners[ActiveTable] = Listeners("table activation")
        self._active = self._load_active(settings.table)
        self.controller = Controller(
            self.model,
            self._active.ik,
            clock=clock,
            rate_hz=settings.rate_hz,
            settings=ControllerSettings(operator_timeout_s=settings.operator_timeout_s),
        )
        self.jobs = JobRunner(settings, model=self.model, tables=self.tables)
        self._started = False
        self._closed = False
        self.ui_url: str | None = None
        """The viser UI's address, set by whoever starts the UI (`emma serve`)."""
        self.closing = threading.Event()
        """Set when the station begins to shut down: long-lived streams end on it."""

    # ------------------------------------------------------------------ life cycle

    def start(self) -> None:
        """Start the controller thread. Idempotent."""
        with self._lock:
            if not self._started:
                # The controller thread shares the GIL with the API's and the UI's threads;
                # Python hands the GIL over every switch interval (5 ms by default), which
                # would bound a tick's wait at 5 ms. 0.5 ms keeps the tick near its own cost.
                sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL_S))
                self.controller.start()
                self._started = True

    @property
    def controller_running(self) -> bool:
        """The controller thread was started and the station not closed."""
        return self._started and not self._closed

    def close(self, *, stop_timeout_s: float = 10.0) -> None:
        """Bring the arm to a stop, cancel every job (recorded as cancelled), join threads."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self.closing.set()
        try:
            if self._started:
                tick = self.controller.state.tick
                try:
                    self.controller.set_mode("stopped")
                except EmmaError:
                    # A browser still holds control: the e-stop is accepted from anyone.
                    self.controller.estop("station shutting down")
                self.wait_until_at_rest(after_tick=tick, timeout_s=stop_timeout_s)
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
        self._listeners.notify(active)
        return active

    def subscribe_table(self, listener: TableListener) -> Callable[[], None]:
        """Call `listener(active)` after each table activation; returns `unsubscribe`."""
        return self._listeners.subscribe(listener)

    def _load_active(self, name: str) -> ActiveTable:
        table = self.tables.load(name)
        return ActiveTable(name=name, table=table, ik=TableIK(self.model, table))

    # ------------------------------------------------------------------ rules

    def is_at_rest(self) -> bool:
        """No commanded motion and the measured joints still (`ControllerState.at_rest`)."""
        return bool(self.controller.state.at_rest)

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

        REST motion commands call this first (the controller checks again); the e-stop
        never does.
        """
        holder = self.controller.operator
        if holder is not None:
            raise OperatorHoldsControlError(
                f"a browser operator ({holder}) holds control; REST motion commands are "
                "refused until they release it (the e-stop is always accepted)"
            )

    def state_after(self, tick: int, *, timeout_s: float = 0.5) -> ControllerState:
        """The first published state after tick `tick` (a command's effect shows there).

        Waits only while the controller thread runs; otherwise (tests stepping a fake
        clock) the latest state at once.
        """
        state = self.controller.state
        if not self.controller.running:
            return state
        deadline = time.monotonic() + timeout_s
        while state.tick <= tick and time.monotonic() < deadline:
            time.sleep(0.002)
            state = self.controller.state
        return state

    def wait_until_at_rest(self, *, after_tick: int, timeout_s: float) -> bool:
        """Poll until a state published after tick `after_tick` shows the arm at rest (a
        state from before a stop command may show a rest that is over), or `timeout_s`
        passes; True when at rest."""
        deadline = time.monotonic() + timeout_s
        while True:
            state = self.controller.state
            if state.tick > after_tick and state.at_rest:
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.02)

    # ------------------------------------------------------------------ commands (API units)

    def set_mode(self, mode: str) -> None:
        """Switch the controller's mode (REST: no browser id, so refused while one holds)."""
        self.controller.set_mode(mode)

    def set_target_ft(self, target_ft: Sequence[float]) -> None:
        """Robotic target (ft, world); `OutOfWorkspaceError` with the nearest point if not."""
        self.controller.set_target(np.asarray(target_ft, dtype=float))

    def set_joint_targets_deg(self, angles_deg: Mapping[str, float]) -> None:
        """Teleop targets of some independent joints by name (deg); the others keep theirs.

        Unlike the sliders (clamped by the controller), an angle outside its joint's limits
        is refused with `JointLimitError`, saying the allowed range; nothing changes.
        """
        lower = np.degrees(self.model.independent_lower)
        upper = np.degrees(self.model.independent_upper)
        targets = {}
        for name, value in angles_deg.items():
            if name not in INDEPENDENT_JOINT_NAMES:
                raise CommandError(
                    f"unknown joint {name!r}; the joints are {', '.join(INDEPENDENT_JOINT_NAMES)}"
                )
            i = INDEPENDENT_JOINT_NAMES.index(name)
            if not (math.isfinite(value) and lower[i] <= value <= upper[i]):
                raise JointLimitError(
                    f"{name} = {value} deg is outside its limits {lower[i]:g} .. {upper[i]:g} deg"
                )
            targets[name] = math.radians(value)
        self.controller.set_joint_targets(targets)
