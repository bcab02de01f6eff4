"""The station: the one set of live objects that the viser UI and the REST API both drive.

    station = Station(load_settings())     # loads the active table; nothing runs yet
    station.start()                        # spawns the controller process, warms kernels
    station.wait_ready(120.0)              # both tiers' kernels compiled, the loop ticks
    station.controller.set_mode("teleop")  # the UI and the API call the same objects
    station.activate_table("coarse")       # NotStoppedError unless stopped and at rest
    station.close()                        # arm to a stop, jobs cancelled, process ended

The controller runs in its own process (`app.control.ProcessController`): nothing this
process does (requests, JSON, the UI, jobs) can delay a tick. Tests that step a
`FakeClock` pass `clock=`: the controller then runs in this process
(`app.control.ThreadController`) and the test drives it.

The station holds no robot logic: motion, limits and stops are the controller's, IK the
table's, training the trainer's. It owns the wiring and the station's rules (which table is
active, when it may change, who may command motion).
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import math
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, TypeVar

import anyio.to_thread
import numpy as np

from app.access.audit import (
    AuditDamagedError,
    AuditTrail,
    AuditUnavailableError,
    Source,
    check_trail,
)
from app.access.roles import Action, Identity, local_admin, refusal, require
from app.access.store import AccessStore
from app.access.throttle import SignInThrottle
from app.access.web import Gate
from app.control.port import ControllerHealth, ControllerPort
from app.data_folder import move_aside, secure_data_folder
from app.errors import (
    ControllerUnavailableError,
    DamagedStoreError,
    NotStoppedError,
    OperatorHoldsControlError,
    StationError,
    TableNotForWorldError,
    UnknownObjectError,
    WorldEditRefusedError,
)
from app.jobs import JobRunner
from app.jogs import JogLog
from app.listeners import Listeners
from app.pool import WorkerPool, station_lanes
from app.pool import tasks as work
from app.replays import ReplaySessions
from app.tables import ActiveTable, TableRegistry
from app.worlds import WorldArchive, WorldChange, table_world_hash
from emma.arm.spec import INDEPENDENT_JOINT_NAMES
from emma.control.controller import CommandError, ControllerSettings, ControllerState, ModeError
from emma.control.state import ServoAnswer
from emma.errors import EmmaError, JointLimitError
from emma.ik.table_ik import TableIK
from emma.motion.preview import PlanPreview

if TYPE_CHECKING:
    from app.door import DoorProcess
    from app.recorder.process import RecorderProcess
    from app.settings import Settings
    from emma.arm.model import Model
    from emma.arm.tank import Obstacle
    from emma.control.clock import Clock
    from emma.motion.sweep import SweepPlan
    from emma.world.file import World

log = logging.getLogger(__name__)

OPERATOR_BACKSTOP = 2.0
"""The controller's own operator watchdog, in units of `operator_timeout_s`."""
SWITCH_INTERVAL_S = 0.0005
"""The interpreter's thread switch interval while a station runs (see `Station.start`)."""

StationStatus = Literal["starting", "ready", "degraded", "stopping"]
T = TypeVar("T")

TableListener = Callable[[ActiveTable], None]

__all__ = ["ActiveTable", "PooledHasher", "Station", "StationStatus"]


STATION_ACTOR = Identity(user=None, role=None, via="anonymous", client="controller")
"""Who records what the controller did by itself (a latched fault): no user."""


def freeze_heap() -> None:
    """Leave what exists now (modules, kernels, the app) out of every later garbage
    collection. A full collection of the web tier's heap takes about 80 ms, held under the
    GIL: one at the wrong moment would hold an e-stop request that long."""
    gc.collect()
    gc.freeze()


class Station:
    """Model, controller, tables and jobs of one station.

    settings: the station's settings (ports are not used here, only by `emma serve`).
    model: the robot and tank (default: `emma.default_model()`), holding the world of
      `settings.world` when one is given.
    clock: with a clock (tests: a FakeClock), the controller runs in this process on it and
      is stepped by the caller; without, in its own process on the real clock.
    workers: run heavy work (sign-in hashing, pictures, bulk IK, planning) in worker
      processes (`app.pool`); default: when the controller runs in its own process. Without,
      the same functions run in the caller's thread (tests).
    """

    def __init__(
        self,
        settings: Settings,
        *,
        model: Model | None = None,
        clock: Clock | None = None,
        workers: bool | None = None,
    ) -> None:
        from emma.world.file import EMPTY, load_world

        secure_data_folder(settings.data)
        try:
            found = check_trail(settings.data)
        except DamagedStoreError:
            if not settings.accept_audit_damage:
                raise
            kept = move_aside(settings.store_path)
            found = f"the station store could not be read; it was moved aside to {kept}"
        if found is not None and not settings.accept_audit_damage:
            raise AuditDamagedError(
                f"the audit trail is not as the station left it: {found}. Restore the data "
                "folder from a backup, or start with --accept-audit-damage to go on from "
                "here (what was found is recorded)"
            )
        self.settings = settings
        self.world = EMPTY if settings.world is None else load_world(settings.world)
        """The tank's contents (`emma serve --world`)."""
        if model is None:
            model = self.world.model()
        elif settings.world is not None:
            model = self.world.model(model)
        self.model = model
        self.worlds = WorldArchive(settings.data / "worlds")
        """The edited world's file and every world this station ran, by hash."""
        self._world_listeners: Listeners[WorldChange] = Listeners("world change")
        self._table_fits = True
        self._ik_context: tuple[tuple[Any, str], work.IkContext] | None = None
        self.tables = TableRegistry(
            self.model, committed_dir=settings.tables_dir, trained_dir=settings.data_tables_dir
        )
        self._lock = threading.RLock()
        self._listeners: Listeners[ActiveTable] = Listeners("table activation")
        self._active = self._load_active(settings.table)
        self.controller_settings = controller_settings = ControllerSettings(
            # The UI judges the holder's page (its own silence, the station's lateness
            # not counted) and stops the arm itself; the controller's watchdog is the
            # backstop for a UI that says nothing at all.
            operator_timeout_s=OPERATOR_BACKSTOP * settings.operator_timeout_s,
            link_timeout_s=None if clock is not None else settings.link_timeout_s,
            late_tick_s=settings.late_tick_ms / 1000.0,
            feedback_timeout_s=settings.drive_feedback_timeout_ms / 1000.0,
        )
        self.controller: ControllerPort
        if clock is not None:
            from app.control.local import ThreadController

            self.controller = ThreadController(
                self.model,
                self._active.ik,
                clock=clock,
                rate_hz=settings.rate_hz,
                settings=controller_settings,
            )
        else:
            from app.control.client import ProcessController

            self.controller = ProcessController(
                self.model,
                table=self._active,
                data=settings.data,
                settings=controller_settings,
                rate_hz=settings.rate_hz,
                plan_delay_s=settings.plan_delay_s,
                command_timeout_s=settings.command_timeout_s,
                drive=settings.drive_config,
                record=settings.recording,
            )
        self.worlds.keep(self.world)
        self.jobs = JobRunner(settings, model=self.model, tables=self.tables)
        self.jobs.worlds = self.worlds
        self.replays = ReplaySessions()
        """The recordings' replays the UI serves (`/replay/<name>`), each its own process."""
        if workers is None:
            workers = clock is None
        self.pool: WorkerPool | None = (
            WorkerPool(station_lanes(settings, work.IkContext.of(self._active.path, self.model)))
            if workers
            else None
        )
        """The worker processes of the heavy work (None: it runs in the caller's thread)."""
        self.tables.render = lambda path, model, title: self.work(
            "plot", work.render_table_png, path, model, title
        )
        self.access = AccessStore(settings.store_path, hasher=PooledHasher(self))
        """Users, tokens and sessions."""
        self.throttle = SignInThrottle()
        """Back-off of failed sign-ins per user and per client."""
        self.audit = AuditTrail(settings.data)
        """The hash-chained record of every command and sign-in."""
        if found is not None:
            log.warning("the audit trail was accepted as found: %s", found)
            self.audit.acknowledge(found, local_admin())
        self.gate = Gate(settings, self.access)
        """Credentials to identities, login tickets, cookies, the Host and Origin rules."""
        self.jogs = JogLog(self.audit)
        """Servo jogs: who runs which, and each one's record in the audit trail."""
        self._jogs_watch = self.controller.subscribe(self.jogs.saw)
        self._started = False
        self._closed = False
        self._last_fault: str | None = None
        self._web_ready = threading.Event()
        if clock is not None:
            self._web_ready.set()  # a stepped controller: the test compiles as it goes
        self.warm_up_s: float | None = None
        """How long this process took to compile or load its kernels (None until done)."""
        self.url: str | None = None
        """The station's address, set by `emma serve` (http(s)://host:port)."""
        self.ui_url: str | None = None
        """The 3-D UI's address, set by whoever starts the UI (`emma serve`)."""
        self.door: DoorProcess | None = None
        self.recorder: RecorderProcess | None = None
        """The flight recorder's process (`emma serve` starts it), or None."""
        """The process that owns the public port (`emma serve` sets it; None in tests that
        serve the app in this process)."""
        self.closing = threading.Event()
        """Set when the station begins to shut down: long-lived streams end on it."""

    # ------------------------------------------------------------------ life cycle

    def start(self) -> None:
        """Start the controller and warm this process's kernels, both in the background
        (`wait_ready`, `status`). Idempotent."""
        with self._lock:
            if self._started:
                return
            # The API's and the UI's threads share one GIL; Python hands it over every
            # switch interval (5 ms by default): 0.5 ms keeps short requests short.
            sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL_S))
            self.controller.start()
            self._faults_watch = self.controller.subscribe(self._record_fault)
            if self.pool is not None:
                self.pool.start(eager=self.settings.eager_workers)
            self._started = True
        if not self._web_ready.is_set():
            threading.Thread(target=self._warm_up, name="emma-warm-up", daemon=True).start()

    def _record_fault(self, state: ControllerState) -> None:
        """A fault the controller latched (a drive's, the link's, a following error) is a
        record of the audit trail, by the station, once."""
        fault = state.fault
        if fault != self._last_fault:
            self._last_fault = fault
            if fault is not None:
                drive = state.drive
                self.audit.record(
                    "fault",
                    STATION_ACTOR,
                    "station",
                    {"tick": state.tick, "drive": None if drive is None else drive.kind},
                    reason=fault,
                )

    def _warm_up(self) -> None:
        from emma.control.warmup import warm_up

        try:
            self.warm_up_s = warm_up(self.model, self.active_table.ik, large_batches=True).seconds
        except Exception:  # a failed warm-up costs speed, never the station
            log.exception("kernel warm-up of the web tier failed")
        freeze_heap()
        self._web_ready.set()

    def wait_ready(self, timeout_s: float) -> bool:
        """Wait until the controller ticks, this process's kernels are compiled and the
        workers started with the station are warm."""
        deadline = time.monotonic() + timeout_s
        if not self.controller.wait_ready(timeout_s):
            return False
        if not self._web_ready.wait(max(0.0, deadline - time.monotonic())):
            return False
        return self.pool is None or self.pool.wait_ready(max(0.0, deadline - time.monotonic()))

    @property
    def status(self) -> StationStatus:
        """The station's status: "starting" (kernels compiling), "ready", "degraded" (the
        controller is lost or restarting), "stopping"."""
        if self.closing.is_set():
            return "stopping"
        health = self.controller.health()
        if health.status in ("lost", "restarting") or health.error is not None:
            return "degraded"
        if self.problems():
            return "degraded"
        if health.status != "running" or not self._web_ready.is_set():
            return "starting"
        if self.pool is not None and not self.pool.wait_ready(0.0):
            return "starting"
        return "ready"

    def problems(self) -> list[str]:
        """What keeps the station from working fully now, in words (`/health`)."""
        found = []
        health = self.controller.health()
        if health.status in ("lost", "restarting"):
            found.append(f"the controller is {health.status}: {health.last_loss}")
        if health.error is not None:
            found.append(f"the controller could not start: {health.error}")
        audit = self.audit.problem
        if audit is not None:
            waiting = self.audit.unstored
            found.append(
                f"the audit trail cannot record ({audit}; {waiting} records wait): commands "
                "are refused, the e-stop acts"
            )
        if self.jobs.store.problem is not None:
            found.append(self.jobs.store.problem)
        state = self.latest_state()
        drive = None if state is None else state.drive
        if drive is not None and drive.link is not None:
            found.append(f"DRIVE LINK LOST: {drive.link}: motion is refused")
        door = self.door
        if door is not None and not door.alive:
            found.append("the door process (the station's port) is down: it is restarting")
        recorder = self.recorder
        if recorder is not None and recorder.problem is not None:
            found.append(f"{recorder.problem}: nothing is recorded until it runs again")
        return found

    def latest_state(self) -> ControllerState | None:
        """The controller's latest state, or None before its first."""
        try:
            return self.controller.state
        except ControllerUnavailableError:
            return None

    def controller_health(self) -> ControllerHealth:
        """The controller's status, process, restarts and last loss."""
        return self.controller.health()

    @property
    def controller_running(self) -> bool:
        """The controller was started, ticks, and the station is not closed."""
        return self._started and not self._closed and self.controller.running

    def close(self, *, stop_timeout_s: float = 10.0) -> None:
        """Bring the arm to a stop, cancel every job (recorded as cancelled), end the
        controller and the replays' processes."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self.closing.set()
        try:
            if self._started and self.controller.running:
                try:
                    tick = self.controller.set_mode("stopped", client_id=self.controller.operator)
                except EmmaError:
                    tick = self.controller.estop("station shutting down")
                self.wait_until_at_rest(after_tick=tick, timeout_s=stop_timeout_s)
        except EmmaError:
            log.exception("the arm could not be stopped cleanly")
        finally:
            if self._started:
                self.controller.stop()
            self._jogs_watch()
            self.jobs.close()
            self.replays.close()
            if self.pool is not None:
                self.pool.close()
            self.audit.close()
            self.access.close()

    def __enter__(self) -> Station:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ tables

    @property
    def active_table(self) -> ActiveTable:
        """The table in use now (name, file, table, IK). Read without the station's lock
        (one reference): the event loop reads it for every state, and must never wait for
        an activation or an edit in progress."""
        return self._active

    def activate_table(self, name: str) -> ActiveTable:
        """Make table `name` the controller's IK table.

        Raises `NotStoppedError` unless the controller is in mode `stopped` and the arm is at
        rest (the new table may map the target to another configuration, so switching
        tables under motion could make the arm jump); `InvalidTableNameError`,
        `UnknownTableError`, `emma.TableError` for names and files that cannot be used.
        """
        self.require_stopped("activating a table")
        # Loading and building the IK (its edge layer: a fraction of a second) happen off
        # the station's lock; the switch itself is checked again under it.
        active = self._load_active(name)
        with self._lock:
            self.require_stopped("activating a table")
            self.controller.set_table(active)
            self._active = active
            self._table_fits = True
        self._listeners.notify(active)
        return active

    @property
    def table_fits(self) -> bool:
        """The active table was trained in the world the station runs (False after an edit
        of the world, until a table trained for it is activated)."""
        with self._lock:
            return self._table_fits

    def require_table(self, action: str) -> ActiveTable:
        """The active table, for `action` that needs its IK; `TableNotForWorldError` while
        it was trained for another world."""
        with self._lock:
            if not self._table_fits:
                raise TableNotForWorldError(f"{action} needs the table IK: {self._why_no_table()}")
            return self._active

    def _why_no_table(self) -> str:
        name = self._active.name
        return (
            f"the active table {name!r} was trained for another world (the station runs "
            f"world {self.world.name!r} revision {self.world.revision} now); retrain it for "
            f"this world (POST /api/v1/jobs with from_table {name!r}) and activate the new "
            "table, or undo the edit"
        )

    def subscribe_table(self, listener: TableListener) -> Callable[[], None]:
        """Call `listener(active)` after each table activation; returns `unsubscribe`."""
        return self._listeners.subscribe(listener)

    def _load_active(self, name: str) -> ActiveTable:
        from emma.errors import ModelMismatchError

        try:
            table = self.tables.load(name)
        except ModelMismatchError as error:
            fitting = self._tables_for_this_world()
            hint = (
                f"; tables trained for this world: {', '.join(fitting)} (--table {fitting[0]})"
                if fitting
                else "; no table here was trained for this world"
            )
            raise ModelMismatchError(f"{error}{hint}") from None
        path = self.tables.entry(name).path
        from emma.control.warmup import compiling

        with compiling(large_batches=True):  # its edge layer's kernels: one compiler a time
            ik = TableIK(self.model, table)
        return ActiveTable(name=name, path=path, table=table, ik=ik)

    def _tables_for_this_world(self) -> list[str]:
        """Names of the tables that load for this station's model (and so its world)."""
        from emma.errors import EmmaError

        fitting = []
        for entry in self.tables.entries():
            try:
                self.tables.load(entry.name)
            except EmmaError:
                continue
            fitting.append(entry.name)
        return fitting

    # ------------------------------------------------------------------ the world

    def subscribe_world(self, listener: Callable[[WorldChange], None]) -> Callable[[], None]:
        """Call `listener(change)` after each edit of the world; returns `unsubscribe`."""
        return self._world_listeners.subscribe(listener)

    def put_object(self, obstacle: Obstacle) -> WorldChange:
        """Add `obstacle` to the world, or replace the object of its name (a move or a
        resize): see `edit_world`."""
        created = obstacle.name not in {o.name for o in self.world.objects}
        return self.edit_world(self.world.with_object(obstacle), created=created)

    def object(self, name: str) -> Obstacle:
        """The world's object `name` (`UnknownObjectError` if there is none)."""
        world = self.world
        try:
            return world.object(name)
        except KeyError:
            names = ", ".join(o.name for o in world.objects) or "none"
            raise UnknownObjectError(
                f"the world has no object {name!r}; its objects: {names}"
            ) from None

    def delete_object(self, name: str) -> WorldChange:
        """Remove object `name` from the world (`UnknownObjectError` if there is none)."""
        self.object(name)
        return self.edit_world(self.world.without_object(name))

    def edit_world(self, world: World, *, created: bool = False) -> WorldChange:
        """Run `world` from now on: only while the arm is stopped at rest.

        The controller's limiter, the web tier's IK checks and the training jobs take the
        new contents; the active table keeps serving only if it was trained for them (an
        undo), else robotic mode and the IK routes are refused until a table trained for
        this world is activated. The change reports the table's nodes it invalidates. The
        world is saved to `<data>/worlds/<name>.toml` and kept in the history. Refused
        with nothing changed: `NotStoppedError`, `WorldEditRefusedError` (the contents
        would come within the legal clearance of the arm where it stands), an
        `emma.WorldFileError` (an object that does not fit the tank).
        """
        from emma.world.impact import table_impact

        self.require_stopped("editing the world")
        # The impact and the new IK (compiled kernels, a fraction of a second) are worked
        # out off the station's lock, from what runs now; under the lock the edit goes
        # ahead only if nothing changed meanwhile.
        before = (self.world, self._active)
        model = world.model(self.model)
        active = self._active
        fits = table_world_hash(active.table) == world.hash
        impact = table_impact(active.table, model)
        serving = (
            ActiveTable(active.name, active.path, active.table, TableIK(model, active.table))
            if fits
            else None
        )
        with self._lock:
            self.require_stopped("editing the world")
            if (self.world, self._active) != before:
                raise WorldEditRefusedError(
                    "the world or the active table changed while this edit was prepared; "
                    "nothing was changed: try again"
                )
            previous = (self.world, self.model, self._table_fits)
            self.world, self.model, self._table_fits = world, model, fits
            try:
                self.controller.set_world(model, serving, self._why_no_table())
            except EmmaError as error:
                self.world, self.model, self._table_fits = previous
                if isinstance(error, ModeError):  # it started moving since the check
                    raise NotStoppedError(f"editing the world: {error}") from None
                raise WorldEditRefusedError(str(error)) from None
            self._active = serving or active
            self.tables.set_model(model)
            self.jobs.model = model
            saved = self.worlds.save_current(world)
            change = WorldChange(world, created, impact, fits, saved)
        self._world_listeners.notify(change)
        return change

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

    def state_after(
        self,
        tick: int,
        *,
        timeout_s: float = 0.5,
        until: Callable[[ControllerState], bool] | None = None,
    ) -> ControllerState:
        """The first published state after tick `tick` (a command's effect shows there),
        passing `until` if given; the latest at `timeout_s`. While the controller loop does
        not run (tests stepping a fake clock), the latest state at once."""
        return self.controller.wait_state(tick, timeout_s=timeout_s, until=until)

    async def state_after_async(
        self,
        tick: int,
        *,
        timeout_s: float = 0.5,
        until: Callable[[ControllerState], bool] | None = None,
    ) -> ControllerState:
        """`state_after` for the event loop: polls every 2 ms, never blocks the loop."""
        deadline = time.monotonic() + timeout_s
        while True:
            state = self.controller.wait_state(tick, timeout_s=0.0, until=until)
            done = state.tick > tick and (until is None or until(state))
            if done or not self.controller.running or time.monotonic() >= deadline:
                return state
            await asyncio.sleep(0.002)

    def wait_until_at_rest(self, *, after_tick: int, timeout_s: float) -> bool:
        """Wait until a state published after tick `after_tick` shows the arm at rest (a
        state from before a stop command may show a rest that is over), or `timeout_s`
        passes; True when at rest."""
        state = self.controller.wait_state(
            after_tick, timeout_s=timeout_s, until=lambda s: bool(s.at_rest)
        )
        return state.tick > after_tick and bool(state.at_rest)

    # ------------------------------------------------------------------ previews

    def preview_target(self, target_ft: Sequence[float] | np.ndarray) -> PlanPreview:
        """What a robotic target would do from where the arm is commanded now (the path,
        its length and duration, the joints' motion), with the active table; no motion.
        Planned in a worker of the "plan" lane (`WorkBusyError` when it is full)."""
        return self.work("plan", work.preview, *self._preview_args(target_ft))

    async def preview_target_async(self, target_ft: Sequence[float] | np.ndarray) -> PlanPreview:
        """`preview_target` for the event loop."""
        return await self.work_async("plan", work.preview, *self._preview_args(target_ft))

    def _preview_args(self, target_ft: Sequence[float] | np.ndarray) -> tuple[Any, ...]:
        state = self.controller.state
        settings = self.controller_settings
        return (
            self.ik_context("a preview"),
            self.settings.rate_hz,
            settings.limiter,
            np.asarray(state.q11_commanded),
            np.asarray(target_ft, dtype=float),
            settings.tcp_speed_ft_s,
            settings.tcp_acceleration_ft_s2,
            float(state.speed_scale),
        )

    def plan_sweep(
        self, region_ft: tuple[float, float, float, float], spacing_ft: float, standoff_ft: float
    ) -> SweepPlan:
        """A sweep's raster over the waste (`emma.motion.sweep.plan_sweep`), planned in a worker
        of the "plan" lane."""
        return self.work(
            "plan", work.sweep, self.ik_context("a sweep"), region_ft, spacing_ft, standoff_ft
        )

    # ------------------------------------------------------------------ heavy work

    def ik_context(self, action: str) -> work.IkContext:
        """The active table's IK as a worker builds it (`TableNotForWorldError` while the
        table was trained for another world)."""
        active = self.require_table(action)
        key = (active.path, self.model.hash)
        cached = self._ik_context
        if cached is None or cached[0] != key:
            cached = (key, work.IkContext.of(active.path, self.model))
            self._ik_context = cached
        return cached[1]

    def work(self, lane: str, function: Callable[..., T], *args: Any) -> T:
        """`function(*args)` in a worker of `lane` (`app.pool`), or in this thread when the
        station runs without workers (tests). The caller's thread only waits."""
        if self.pool is None:
            return function(*args)
        return self.pool.run(lane, function, *args)

    async def work_async(self, lane: str, function: Callable[..., T], *args: Any) -> T:
        """`work` for the event loop (it never runs the work itself)."""
        if self.pool is None:
            return await anyio.to_thread.run_sync(function, *args)
        return await self.pool.run_async(lane, function, *args)

    # ------------------------------------------------------------------ commands

    def command(
        self,
        actor: Identity,
        source: Source,
        kind: str,
        action: Action,
        params: Mapping[str, Any],
        run: Callable[[], T],
    ) -> T:
        """Run one command for `actor` under the role policy, and record it.

        The one door of every command, from the UI and the API alike:

        1. the sender's rights as they stand now (`Gate.recheck`: a user removed, a role
           lowered, a session signed out or expired, a token revoked since it connected),
           then the role policy: refused (`SignInRequiredError` 401, `AccessDeniedError`
           403) with a record of the refusal;
        2. the record `requested`, stored before anything runs (`AuditUnavailableError`,
           503, when the trail cannot take it: the command is refused, nothing moves);
        3. `run()`, and its outcome queued: `accepted`, or `refused` with the station's or
           the robot's reason.

        The e-stop is never refused: it runs first and is recorded after (queued, kept
        until the store takes it).
        """
        params = dict(params)
        actor, changed = self.gate.recheck(actor)
        why = refusal(actor, action)
        if why is not None:
            if changed is not None:
                why = f"{why} ({changed})"
            self.audit.record(kind, actor, source, params, outcome="refused", reason=why)
            require(actor, action, why)
        if action == "estop":
            result = run()
            self.audit.record(kind, actor, source, params)
            return result
        try:
            request = self.audit.append(kind, actor, source, params, outcome="requested")
        except AuditUnavailableError as error:
            self.audit.record(kind, actor, source, params, outcome="refused", reason=str(error))
            raise
        outcome = {**params, "request": request}
        try:
            result = run()
        except (EmmaError, StationError) as error:
            reason = str(error) or type(error).__name__
            self.audit.record(kind, actor, source, outcome, outcome="refused", reason=reason)
            raise
        self.audit.record(kind, actor, source, outcome)
        return result

    # ------------------------------------------------------------------ servo jogging

    def servo(
        self,
        actor: Identity,
        source: Source,
        sender: str,
        velocity_ft_s: Sequence[float],
        *,
        frame: str = "tank",
        gripper_deg_s: float = 0.0,
        client_id: str | None = None,
        check: Callable[[], None] | None = None,
    ) -> ServoAnswer:
        """One servo command of a jog (the jog pad, the websocket, the HTTP form).

        Every message is checked like a command (`command`): the sender's rights as they
        stand now and the role policy (an operator), then control (`client_id`: the page
        that holds it; REST: refused while a browser holds it); the trail gets one record
        per jog (`app.jogs`), written ahead at its start. A refused message lets go of the
        sender's jog at once (the arm decelerates; nothing waits for the dead-man).
        sender: who streams (a websocket, a token, a page), so that its jog is its own.
        check: the route's own rule (control), run once the rights are checked; what it
        raises is refused and recorded like the controller's refusals.
        """
        velocity = [float(v) for v in velocity_ft_s]
        params: dict[str, Any] = {
            "frame": frame,
            "velocity_ft_s": velocity,
            "gripper_deg_s": float(gripper_deg_s),
        }
        actor, changed = self.gate.recheck(actor)
        why = refusal(actor, "motion")
        if why is not None:
            why = why if changed is None else f"{why} ({changed})"
            self.let_go(sender, client_id)
            self.jogs.refused(sender, actor, source, params, why)
            require(actor, "motion", why)
        moving = any(velocity) or gripper_deg_s != 0.0
        try:
            if moving and check is not None:
                check()
            if moving and not self.jogs.running(sender):
                self.jogs.start(sender, actor, source, params)
            answer = self.controller.servo(
                velocity,
                frame=frame,
                gripper_rad_s=math.radians(gripper_deg_s),
                client_id=client_id,
            )
        except (EmmaError, StationError) as error:
            self.let_go(sender, client_id)
            self.jogs.refused(sender, actor, source, params, str(error) or type(error).__name__)
            raise
        if moving or answer.jog:
            self.jogs.started(sender, answer.jog)
        return answer

    def let_go(self, sender: str, client_id: str | None = None) -> None:
        """Let go of `sender`'s jog, if it runs (a stop: never refused, never recorded
        apart from the jog's own record)."""
        if not self.jogs.running(sender):
            return
        with contextlib.suppress(EmmaError, StationError):
            self.controller.servo((0.0, 0.0, 0.0), client_id=client_id or self.controller.operator)

    # ------------------------------------------------------------------ commands (API units)

    def set_mode(self, mode: str) -> int:
        """Switch the controller's mode (REST: no browser id, so refused while one holds)."""
        return self.controller.set_mode(mode)

    def set_target_ft(self, target_ft: Sequence[float]) -> int:
        """Robotic target (ft, world); `OutOfWorkspaceError` with the nearest point if not."""
        return self.controller.set_target(np.asarray(target_ft, dtype=float))

    def set_joint_targets_deg(self, angles_deg: Mapping[str, float]) -> int:
        """Teleop targets of some independent joints by name (deg); the others keep theirs.

        Unlike the sliders (clamped by the controller), an angle outside its joint's limits
        is refused with `JointLimitError`, saying the allowed range; nothing changes.
        """
        lo_rad, hi_rad = self.model.independent_lower, self.model.independent_upper
        lower, upper = np.degrees(lo_rad), np.degrees(hi_rad)
        targets = {}
        for name, value in angles_deg.items():
            if name not in INDEPENDENT_JOINT_NAMES:
                raise CommandError(
                    f"unknown joint {name!r}; the joints are {', '.join(INDEPENDENT_JOINT_NAMES)}"
                )
            i = INDEPENDENT_JOINT_NAMES.index(name)
            # A hair of slack: the limits in degrees are rounded from radians.
            slack = 1e-9
            if not (math.isfinite(value) and lower[i] - slack <= value <= upper[i] + slack):
                raise JointLimitError(
                    f"{name} = {value} deg is outside its limits {lower[i]:g} .. {upper[i]:g} deg"
                )
            targets[name] = float(np.clip(math.radians(value), lo_rad[i], hi_rad[i]))
        return self.controller.set_joint_targets(targets)


class PooledHasher:
    """Password hashing in the station's sign-in worker (never this process's threads)."""

    def __init__(self, station: Station) -> None:
        self._station = station

    def hash(self, password: str) -> str:
        from app.access.passwords import argon2_hash

        return self._station.work("sign-in", argon2_hash, password)

    def verify(self, password_hash: str, password: str) -> tuple[bool, bool]:
        from app.access.passwords import argon2_verify

        return self._station.work("sign-in", argon2_verify, password_hash, password)
