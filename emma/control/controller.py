"""The controller: modes, stops, the fixed-rate loop and the state it publishes.

    c = Controller(model, ik, clock=FakeClock())     # tests; the station uses the real clock
    c.set_mode("teleop")
    c.set_joint_targets(q11)                         # rad, the 11 independent joints
    c.run_ticks(50)                                  # one second at 50 Hz, instantly
    c.state.q_measured                               # (20,) rad

Every tick: the mode asks for a velocity of the 11 independent joints (teleop: slew
towards the joint targets, or the jog velocity; robotic: the next point of the path; stopped:
none), the limiter (`emma.motion.limiter`) makes it safe, the plant (`emma.control.plant`)
follows the commanded angles and reports where the joints are, and a frozen
`ControllerState` goes to every subscriber. The commanded state is continuous across every
mode switch and stop: a new mode starts from where the arm is, at its velocity, and slows it
to what it asks.

Stops: `estop` latches (decelerate at the acceleration limits, hold, `reset` clears it and
does not restart motion); a following-error fault latches likewise; a jog stream with no
update for `jog_timeout_s` is held; the browser that holds control (`claim_operator`) must
send `operator_heartbeat` at least every `operator_timeout_s`, or the arm makes a controlled
stop. While a browser holds control, motion commands must carry its id (`client_id`); others
get `ControlHeldError` (the API's 409). The e-stop is accepted from anyone.

What never waits: `estop` takes no lock (it leaves a request that the next tick latches
before anything else), and the tick never plans. A robotic target is solved and its path
planned on the caller's thread, outside the lock; the plan is installed only if nothing
came in between (an e-stop, a mode change, a newer target, a reset or a stop of any kind
make it stale: it is dropped, and the caller gets `StalePlanError`). The other commands take
the lock for a few microseconds. A subscriber's callback runs on its own thread and only
ever sees the latest state.

Tick health: each state carries the period achieved since the previous tick, the count of
late ticks (a period above `late_tick_s`, logged) and of missed ones (skipped, never caught
up in a burst), and the worst tick computing time since start. `link_heartbeat` is the
station's side of a process boundary: with `link_timeout_s` set, a link silent that long
while the arm may move makes a controlled stop.
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal

import numpy as np

from emma.arm.clearance import clearance as clearance_of
from emma.arm.clearance import pair_clearances, surface_name, tank_clearances
from emma.arm.model import Model
from emma.arm.spec import (
    INDEPENDENT_JOINT_NAMES,
    INDEPENDENT_OF_JOINT,
    JOINT_NAMES,
    LINK_NAMES,
    N_INDEPENDENT,
    N_JOINTS,
)
from emma.control.clock import Clock, RealClock
from emma.control.health import TickHealth, TickTiming
from emma.control.mailbox import Mailbox
from emma.control.plant import Plant, SimulatedPlant
from emma.control.stops import Stops
from emma.control.watchdogs import Watchdogs
from emma.errors import (
    CancelledCommandError,
    CommandError,
    ConfigurationError,
    ControlHeldError,
    EmmaError,
    ModeError,
    NonFiniteError,
    OutOfWorkspaceError,
    ShapeError,
    StalePlanError,
)
from emma.motion.follower import PathFollower
from emma.motion.limiter import Limiter, LimiterSettings, slew_velocity
from emma.motion.planning import LocalPlanning, Planning, Speeds, TaskPlan, TaskState, TaskStatus

if TYPE_CHECKING:
    from emma.ik.table_ik import TableIK

log = logging.getLogger(__name__)

Mode = Literal["robotic", "teleop", "stopped"]
MODES: tuple[Mode, ...] = ("robotic", "teleop", "stopped")

HOME_Q11_DEG: tuple[float, ...] = (0.0, 15.0, 25.0, 35.0, 25.0, 0.0, 20.0, 0.0, 0.0, 0.0, 10.0)
"""Where a new controller's arm starts (deg, 11 independent joints): legal, TCP near
(24.6, 0, 17.1) ft, 6.6 ft from the tank."""


# ---------------------------------------------------------------------- settings and state


@dataclass(frozen=True)
class ControllerSettings:
    """Speeds, time-outs and thresholds of the controller (SI-ish core units: ft, rad, s).

    tcp_speed_ft_s: TCP speed limit in robotic mode (times the operator's speed scale).
    tcp_acceleration_ft_s2: how fast the TCP speeds up and slows down along a path.
    jog_timeout_s: a jog stream older than this is stale: decelerate and hold.
    operator_timeout_s: the controlling browser silent this long: controlled stop.
    following_error_rad: commanded minus measured beyond this on any joint: fault.
    plant_lag_s: time constant of the default simulated plant.
    link_timeout_s: with a value, `link_heartbeat` must come at least this often while the
      arm may move, or it makes a controlled stop (None: no link is watched).
    late_tick_s: a tick whose period since the previous one exceeds this is late (counted,
      logged).
    """

    tcp_speed_ft_s: float = 0.75
    tcp_acceleration_ft_s2: float = 0.5
    jog_timeout_s: float = 0.25
    operator_timeout_s: float = 1.0
    following_error_rad: float = math.radians(5.0)
    plant_lag_s: float = 0.05
    link_timeout_s: float | None = None
    late_tick_s: float = 0.030
    limiter: LimiterSettings = field(default_factory=LimiterSettings)

    def __post_init__(self) -> None:
        positive = (
            self.tcp_speed_ft_s,
            self.tcp_acceleration_ft_s2,
            self.jog_timeout_s,
            self.operator_timeout_s,
            self.following_error_rad,
            self.late_tick_s,
            *(() if self.link_timeout_s is None else (self.link_timeout_s,)),
        )
        if not all(math.isfinite(v) and v > 0 for v in positive):
            raise ConfigurationError(
                "controller speeds, time-outs, tick thresholds and following error must be "
                "finite and > 0"
            )


@dataclass(frozen=True, eq=False)
class ControllerState:
    """What the controller did on one tick. Arrays are read-only; angles in rad, ft, s.

    q_commanded, q_measured, dq_commanded, dq_measured: (20,) angles and velocities.
    q11_commanded: (11,) the independent joints commanded.
    joint_targets: (11,) the teleop targets; outside teleop, the commanded joints (what
      a slider shows).
    tcp_ft, tcp_commanded_ft: (3,) measured and commanded TCP.
    target_ft: (3,) the robotic target, or None; ik_error_ft its IK error.
    jog: (11,) rad/s of a live jog stream, or None.
    limits: words for every limit that shaped this tick's motion.
    stop_reasons: words for why the arm is stopping or held (e-stop, fault, operator lost,
      stale jog stream); empty while it moves freely.
    tank_clearance_ft, self_clearance_ft: smallest clearances of the measured arm.
    path_ft: (M, 3) the path being followed, or None; path_length_ft, path_progress_ft.
    rejected: the last refused command and why, or None.
    tick_duration_s: computing time of this tick (s, machine time, for monitoring).
    estop_received_s: clock time at which the latched e-stop's request arrived, or None.
    tick_period_s: clock time since the previous tick (s; `1 / rate_hz` when on time).
    late_ticks, missed_ticks: since start, ticks later than `late_tick_s` and tick slots
      skipped because the loop was late.
    worst_tick_s, worst_period_s: since start, the longest tick computing time and period.
    task: the task in robotic mode (a sweep), running or the last one, or None.
    planning: what is being planned now (a target, a sweep), or None.
    """

    tick: int
    time_s: float
    mode: Mode
    q_commanded: np.ndarray
    q_measured: np.ndarray
    dq_commanded: np.ndarray
    dq_measured: np.ndarray
    q11_commanded: np.ndarray
    joint_targets: np.ndarray
    tcp_ft: np.ndarray
    tcp_commanded_ft: np.ndarray
    target_ft: np.ndarray | None
    ik_error_ft: float | None
    jog: np.ndarray | None
    speed_scale: float
    limits: tuple[str, ...]
    stop_reasons: tuple[str, ...]
    estopped: bool
    fault: str | None
    operator: str | None
    tank_clearance_ft: float
    self_clearance_ft: float
    path_ft: np.ndarray | None
    path_length_ft: float | None
    path_progress_ft: float | None
    following_error_rad: float
    rejected: str | None
    tick_duration_s: float
    estop_received_s: float | None = None
    tick_period_s: float = 0.0
    late_ticks: int = 0
    missed_ticks: int = 0
    worst_tick_s: float = 0.0
    worst_period_s: float = 0.0
    task: TaskState | None = None
    planning: str | None = None
    """A robotic target or task being planned now (its words), or None: the arm is about
    to move, so it is not at rest."""

    def __setstate__(self, values: dict[str, object]) -> None:
        # Unpickled arrays come back writable: a state stays read-only across processes.
        for value in values.values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
        self.__dict__.update(values)

    @property
    def at_rest(self) -> bool:
        """No commanded motion, the measured joints still (below `REST_RAD_S`), and no
        target or task being planned: "at rest" means arrived or stopped, not "about to
        go"."""
        return self.planning is None and at_rest(self.dq_commanded, self.dq_measured)


MIN_SPEED_SCALE = 0.01
"""The smallest speed scale: below it the arm crawls so slowly that it seems stopped
while it is not (a denormal such as 5e-324 was once accepted)."""

REST_RAD_S = 1e-4
"""Measured joints slower than this are still: with no commanded motion, the arm rests."""


def at_rest(dq_commanded: np.ndarray, dq_measured: np.ndarray) -> bool:
    """No commanded motion and every measured joint slower than `REST_RAD_S`."""
    return not np.any(dq_commanded) and float(np.max(np.abs(dq_measured))) < REST_RAD_S


def home_q(model: Model) -> np.ndarray:
    """The home configuration `(20,)` rad (`HOME_Q11_DEG`), clamped into the model's limits."""
    q11 = np.clip(np.radians(HOME_Q11_DEG), model.independent_lower, model.independent_upper)
    return q11[list(INDEPENDENT_OF_JOINT)]


def _point(p: np.ndarray) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) ft"


def _read_only(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out


# ---------------------------------------------------------------------- the controller


class Controller:
    """Modes, stops, limiter and plant at a fixed rate.

    model: the robot. ik: the table IK for robotic mode (None: robotic targets are refused).
    clock: time source (default `RealClock`; tests pass `FakeClock`).
    rate_hz: tick rate (default 50 Hz); dt = 1 / rate_hz is used for every tick.
    plant: the drives (default `SimulatedPlant` with `settings.plant_lag_s`).
    settings: speeds, time-outs, limiter settings. initial_q: (20,) rad start (default home).
    estop_reason: start with the e-stop latched for this reason (a restart after a loss).
    planner: plans a robotic target (default `PathFollower.plan`; tests slow it down).
    planning: where plans are made (default `LocalPlanning(planner)`: the caller's thread;
    the controller process makes them in a planner process of their own).
    """

    def __init__(
        self,
        model: Model,
        ik: TableIK | None = None,
        *,
        clock: Clock | None = None,
        rate_hz: float = 50.0,
        plant: Plant | None = None,
        settings: ControllerSettings | None = None,
        initial_q: np.ndarray | None = None,
        estop_reason: str | None = None,
        planner: Callable[..., PathFollower] | None = None,
        planning: Planning | None = None,
    ) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ConfigurationError(f"rate_hz must be a positive number; got {rate_hz}")
        self.model = model
        self.settings = settings if settings is not None else ControllerSettings()
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self._clock: Clock = clock if clock is not None else RealClock()
        self._ik = ik
        self._no_ik: str | None = None  # why there is no IK, when there is none
        self._limiter = Limiter(model, self.dt, self.settings.limiter)
        q0 = home_q(model) if initial_q is None else np.asarray(initial_q, dtype=float)
        q11 = self._reduce(q0)
        q11 = np.clip(q11, model.independent_lower, model.independent_upper)
        self._plant: Plant = (
            plant if plant is not None else SimulatedPlant(q0, lag_s=self.settings.plant_lag_s)
        )
        self._plant.reset(self._expand(q11))

        self._lock = threading.RLock()
        self._q11 = q11
        self._dq11 = np.zeros(N_INDEPENDENT)
        self._margins: np.ndarray | None = None  # limiter margins of _q11, when known
        self._q_measured = self._expand(q11)
        self._dq_measured = np.zeros_like(self._q_measured)
        self._mode: Mode = "stopped"
        self._speed_scale = 1.0
        self._joint_targets = q11.copy()
        self._jog: np.ndarray | None = None
        self._jog_time = 0.0
        self._target_ft: np.ndarray | None = None
        self._ik_error_ft: float | None = None
        self._follower: PathFollower | None = None
        self._task: TaskState | None = None  # the follower's task, when it follows one
        self._task_cancel = False
        self._planning: Planning = planning if planning is not None else LocalPlanning(planner)
        self._planning_what: str | None = None  # what is being planned now (the state says)
        self._planning_epoch = -1
        # Bumped by everything that makes a plan in progress stale (see `set_target`).
        self._epoch = 0
        # E-stop requests: appended without a lock, latched by the next tick.
        self._stops = Stops(estop_reason, self._clock.now())
        self._rejected: str | None = None
        self._watchdogs = Watchdogs(
            self._clock, self.settings.operator_timeout_s, self.settings.link_timeout_s
        )
        self._tick = 0
        self._last_tick_time = self._clock.now() - self.dt
        self._health = TickHealth(self.dt, self.settings.late_tick_s)

        self._mailboxes: list[Mailbox[ControllerState]] = []
        self._thread: threading.Thread | None = None
        self._halt = threading.Event()
        self._state = self._build_state(self._clock.now(), (), np.zeros(N_JOINTS), 0.0)

    # ------------------------------------------------------------------ small helpers

    def _expand(self, q11: np.ndarray) -> np.ndarray:
        return np.asarray(q11)[list(INDEPENDENT_OF_JOINT)]

    def _reduce(self, q: np.ndarray) -> np.ndarray:
        """20 -> 11 by the mean of each coupled group (measured joints may disagree)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (N_JOINTS,):
            raise ShapeError(f"q must have shape (20,); got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise NonFiniteError("q holds NaN or infinite values; only finite angles are allowed")
        E = self.model.coupling_matrix
        return (q @ E) / E.sum(axis=0)

    def _require_control(self, client_id: str | None) -> None:
        self._watchdogs.require(client_id)

    def _require_unlatched(self, action: str) -> None:
        self._stops.require_unlatched(action)

    def _require_mode(self, mode: Mode, action: str) -> None:
        self._require_unlatched(action)
        if self._mode != mode:
            raise ModeError(f"{action} needs mode {mode!r}; the mode is {self._mode!r}")

    def _reject(self, message: str, error: type[EmmaError] = CommandError) -> EmmaError:
        self._rejected = message
        return error(message)

    def _refuse(self, message: str, nearest: np.ndarray, reason: str) -> OutOfWorkspaceError:
        self._rejected = message
        return OutOfWorkspaceError(message, nearest_ft=nearest, reason=reason)

    def _vector11(self, values: object, name: str, base: np.ndarray) -> np.ndarray:
        """An (11,) array, or a mapping of independent joint names to values over `base`."""
        if isinstance(values, Mapping):
            out = base.copy()
            for key, value in values.items():
                if key not in INDEPENDENT_JOINT_NAMES:
                    raise self._reject(
                        f"{name}: unknown joint {key!r}; the joints are "
                        f"{', '.join(INDEPENDENT_JOINT_NAMES)}"
                    )
                out[INDEPENDENT_JOINT_NAMES.index(key)] = float(value)
        else:
            try:
                out = np.array(values, dtype=float).reshape(-1)
            except (TypeError, ValueError) as error:
                raise self._reject(f"{name} must be 11 numbers: {error}", ShapeError) from None
            if out.shape != (N_INDEPENDENT,):
                raise self._reject(
                    f"{name} must hold 11 values (the independent joints); got {out.size}",
                    ShapeError,
                )
        if not np.all(np.isfinite(out)):
            raise self._reject(
                f"{name} holds NaN or infinite values: rejected, nothing moved", NonFiniteError
            )
        return out

    def _stop_point(self) -> np.ndarray:
        """Where the present motion ends when braked from now on (11,), inside the limits."""
        point = self._limiter.stop_point(self._q11, self._limiter.brake(self._dq11))
        return np.clip(point, self._limiter.lower, self._limiter.upper)

    # ------------------------------------------------------------------ life cycle

    def start(self) -> None:
        """Run the loop in its own thread at `rate_hz` (idempotent)."""
        with self._lock:
            if self._thread is not None and self._thread.is_alive():
                return
            self._halt.clear()
            self._thread = threading.Thread(
                target=self.run, args=(self._halt,), name="emma-controller", daemon=True
            )
            self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the loop thread (the arm is held where it is commanded)."""
        self._halt.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=timeout_s)
        self._thread = None
        for mailbox in list(self._mailboxes):
            mailbox.close()
        self._mailboxes.clear()

    @property
    def running(self) -> bool:
        """True while the loop thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def run(
        self,
        halt: threading.Event,
        *,
        before_tick: Callable[[], object] | None = None,
        after_tick: Callable[[ControllerState], object] | None = None,
    ) -> None:
        """The fixed-rate loop, in the calling thread, until `halt` is set.

        before_tick: called at each tick's time, before the tick (a process host reads its
        e-stop and heartbeat inputs there). after_tick: called with each published state.
        A tick that raises latches a fault and the loop goes on holding the arm.
        """
        failures = 0
        while not halt.is_set():
            self._clock.sleep_until(self._last_tick_time + self.dt)
            if halt.is_set():
                break
            try:
                if before_tick is not None:
                    before_tick()
                state = self.step()
                if after_tick is not None:
                    after_tick(state)
                failures = 0
            except Exception as error:  # the loop must keep holding the arm
                failures += 1
                log.exception("controller tick failed")
                with self._lock:
                    self._stops.latch_fault(f"internal error: {error}")
                    self._mode = "stopped"
                    self._epoch += 1
                    self._last_tick_time = self._clock.now()
                if failures > 10:
                    log.error("controller stopped after repeated failures")
                    break
            if self._clock.now() - self._last_tick_time > self.dt:
                # Ticks that were missed are skipped, not caught up in a burst.
                self._last_tick_time = self._clock.now() - self.dt

    def run_ticks(self, n: int) -> ControllerState:
        """Run `n` ticks here, paced by the clock (instant with a `FakeClock`)."""
        for _ in range(int(n)):
            self._clock.sleep_until(self._last_tick_time + self.dt)
            self.step()
        return self._state

    def run_for(self, seconds: float) -> ControllerState:
        """Run ticks for `seconds` of clock time (rounded to whole ticks)."""
        return self.run_ticks(round(seconds * self.rate_hz))

    # ------------------------------------------------------------------ state

    @property
    def state(self) -> ControllerState:
        """The state published by the latest tick."""
        return self._state

    def subscribe(self, callback: Callable[[ControllerState], object]) -> Callable[[], None]:
        """Call `callback(state)` with published states on its own thread; returns
        `unsubscribe`. A slow callback skips states, it never holds up the loop."""
        mailbox: Mailbox[ControllerState] = Mailbox(callback)
        with self._lock:
            self._mailboxes.append(mailbox)
        mailbox.put(self._state)

        def unsubscribe() -> None:
            with self._lock:
                if mailbox in self._mailboxes:
                    self._mailboxes.remove(mailbox)
            mailbox.close()

        return unsubscribe

    def timing(self, since_tick: int = 0) -> TickTiming:
        """The last `TIMING_TICKS` ticks after `since_tick`: periods and computing times."""
        return self._health.timing(since_tick)

    @property
    def clock(self) -> Clock:
        """The clock the controller reads time from."""
        return self._clock

    @property
    def operator(self) -> str | None:
        """The id of the browser that holds control, or None."""
        return self._watchdogs.operator

    @property
    def ik(self) -> TableIK | None:
        """The table IK robotic mode uses."""
        return self._ik

    # ------------------------------------------------------------------ operator rule

    def claim_operator(self, client_id: str) -> bool:
        """Take control for `client_id`; False while another client holds it."""
        with self._lock:
            return self._watchdogs.claim(client_id)

    def release_operator(self, client_id: str) -> int:
        """Give control back (no stop: position targets persist). Ignored from non-holders."""
        with self._lock:
            self._watchdogs.release(client_id)
            return self._tick

    def operator_heartbeat(self, client_id: str) -> int:
        """The holder's browser is alive; from others it is ignored."""
        with self._lock:
            self._watchdogs.heartbeat(client_id)
            return self._tick

    def operator_disconnected(self, client_id: str, reason: str | None = None) -> int:
        """The holder's browser is gone (or its page fell silent: `reason` says how long):
        controlled stop and control released."""
        with self._lock:
            if self._watchdogs.disconnected(client_id):
                self._controlled_stop(reason or f"operator lost: {client_id} disconnected")
            return self._tick

    def _controlled_stop(self, reason: str) -> None:
        if self._mode != "stopped":
            self._enter_mode("stopped")
            self._stops.note = reason

    # ------------------------------------------------------------------ the link

    def link_heartbeat(self) -> None:
        """The station on the other side of a process boundary is alive (no lock taken)."""
        self._watchdogs.link_heartbeat()

    def link_lost(self, reason: str) -> None:
        """The station is known to be gone: the next tick makes a controlled stop and
        releases control (no lock taken)."""
        self._watchdogs.link_lost(reason)

    # ------------------------------------------------------------------ commands

    def set_mode(self, mode: str, *, client_id: str | None = None) -> int:
        """Switch to "robotic", "teleop" or "stopped" without a jump.

        The new mode starts from the commanded state: teleop targets the point where the
        present motion would stop, robotic holds until a target is set, stopped brakes.
        Returns the tick after which it holds (as every command does).
        """
        if mode not in MODES:
            raise CommandError(f"mode must be one of {', '.join(MODES)}; got {mode!r}")
        with self._lock:
            self._require_control(client_id)
            if mode != "stopped":
                self._require_unlatched(f"mode {mode!r}")
            if mode != self._mode:
                self._enter_mode(mode)
            return self._tick

    def _enter_mode(self, mode: Mode) -> None:
        why = self._stops.latched()
        self._end_task("; ".join(["stopped", *why]) if mode == "stopped" else f"mode {mode!r}")
        self._epoch += 1  # a plan in progress is stale now
        self._mode = mode
        self._stops.note = None
        self._jog = None
        self._follower = None
        self._target_ft = None
        self._ik_error_ft = None
        self._joint_targets = self._stop_point()

    def set_joint_targets(self, q11: object, *, client_id: str | None = None) -> int:
        """Teleop targets for the 11 independent joints (rad): an (11,) array, or a mapping
        of joint names to angles (the others keep their targets). Clamped into the limits;
        they persist until changed. NaN or infinity: `NonFiniteError`, nothing changes."""
        with self._lock:
            self._require_control(client_id)
            self._require_mode("teleop", "joint targets")
            base = self._joint_targets if self._jog is None else self._q11
            targets = self._vector11(q11, "joint targets", base)
            self._joint_targets = np.clip(targets, self._limiter.lower, self._limiter.upper)
            self._jog = None
            self._rejected = None
            return self._tick

    def jog(self, dq11: object, *, client_id: str | None = None) -> int:
        """Teleop jog: velocities of the 11 independent joints (rad/s; an (11,) array or a
        mapping of names). Each call refreshes the stream; with no update for
        `jog_timeout_s` the arm decelerates and holds."""
        with self._lock:
            self._require_control(client_id)
            self._require_mode("teleop", "jog")
            self._jog = self._vector11(dq11, "jog velocities", np.zeros(N_INDEPENDENT))
            self._jog_time = self._clock.now()
            self._rejected = None
            return self._tick

    def set_target(
        self,
        target_ft: object,
        *,
        client_id: str | None = None,
        cancelled: Callable[[], bool] | None = None,
    ) -> int:
        """Robotic target point (ft, world). Plans a path from the commanded state (no jump)
        and follows it. Out of the workspace: `OutOfWorkspaceError` with the nearest
        reachable point, and the arm goes on as before.

        The IK and the plan run here, on the caller's thread, with no lock held: the tick
        and the e-stop never wait for them. The plan is installed only if nothing made it
        stale meanwhile (an e-stop, any stop, a mode change, a reset, a newer target):
        otherwise `StalePlanError`, and the arm goes on with what it was doing. cancelled:
        asked (under the lock) just before the plan is installed; True drops it
        (`CancelledCommandError`: its sender stopped waiting).
        """
        try:
            target = np.array(target_ft, dtype=float).reshape(-1)
        except (TypeError, ValueError) as error:
            raise CommandError(f"target must be 3 numbers (x, y, z ft): {error}") from None
        with self._lock:
            self._require_control(client_id)
            self._require_mode("robotic", "a robotic target")
            if target.shape != (3,):
                raise self._reject(f"target must be 3 numbers (x, y, z ft); got {target.size}")
            if not np.all(np.isfinite(target)):
                raise self._reject(
                    "target holds NaN or infinite values: rejected, nothing moved",
                    NonFiniteError,
                )
            if self._ik is None:
                why = self._no_ik or "none is active"
                raise self._reject(f"robotic targets need an IK table; {why}", ModeError)
            # A newer target makes every plan still in progress stale.
            self._epoch += 1
            epoch, ik = self._epoch, self._ik
            q11, dq11 = self._q11.copy(), self._dq11.copy()
        with self._rejecting(), self._planning_of(epoch, f"target {_point(target)}"):
            follower, answer_error = self._planning.plan(
                "target", ik, self._limiter, self.model, target, q11, dq11, self._speeds()
            )[:2]
            return self._install(follower, target, answer_error, epoch, None, cancelled)

    def _install(
        self,
        follower: PathFollower,
        target: np.ndarray,
        answer_error: float,
        epoch: int,
        task: TaskState | None,
        cancelled: Callable[[], bool] | None = None,
    ) -> int:
        """Follow a plan made off the lock, unless something made it stale meanwhile or
        its sender stopped waiting for it (`cancelled`)."""
        with self._lock:
            what = "target" if task is None else f"{task.kind} starting at"
            if cancelled is not None and cancelled():
                self._rejected = (
                    f"{what} {_point(target)} cancelled: its sender stopped waiting; "
                    "nothing moved for it"
                )
                raise CancelledCommandError(self._rejected)
            if self._epoch != epoch:
                raise StalePlanError(
                    f"{what} {_point(target)} dropped: a stop, a mode change or a newer "
                    "command came in while its path was planned; nothing moved for it"
                )
            self._end_task(
                "replaced by a new target" if task is None else f"replaced by a new {task.kind}"
            )
            self._epoch += 1
            self._follower = follower
            self._target_ft = target
            self._ik_error_ft = answer_error
            self._rejected = None
            self._task, self._task_cancel = task, False
            return self._tick

    # ------------------------------------------------------------------ tasks

    def start_sweep(
        self,
        points_ft: object,
        *,
        client_id: str | None = None,
        cancelled: Callable[[], bool] | None = None,
    ) -> int:
        """Run a sweep (robotic mode): a path planned from the commanded state to the
        first of `points_ft` `(N, 3)` ft, then along the points (straight between them,
        configurations from the table IK) under every limit, at the TCP speed limit times
        the speed scale. Planned like `set_target` (no lock held; `StalePlanError` if
        something made it stale); a point the table cannot serve refuses the whole sweep
        (`CommandError`), and nothing moves."""
        try:
            points = np.array(points_ft, dtype=float)
        except (TypeError, ValueError) as error:
            raise CommandError(f"a sweep is (N, 3) points (x, y, z ft): {error}") from None
        with self._lock:
            self._require_control(client_id)
            self._require_mode("robotic", "a sweep")
            if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
                raise self._reject(f"a sweep is 2 or more points (x, y, z ft); got {points.shape}")
            if not np.all(np.isfinite(points)):
                raise self._reject("a sweep with NaN or infinite points: rejected", NonFiniteError)
            if self._ik is None:
                why = self._no_ik or "none is active"
                raise self._reject(f"a sweep needs an IK table; {why}", ModeError)
            self._epoch += 1
            epoch, ik = self._epoch, self._ik
            q11, dq11 = self._q11.copy(), self._dq11.copy()
        with self._rejecting(), self._planning_of(epoch, f"sweep of {len(points)} points"):
            plan = self._planning.plan(
                "sweep", ik, self._limiter, self.model, points, q11, dq11, self._speeds()
            )
            assert isinstance(plan, TaskPlan)
            follower, answer_error, task, end = plan
            return self._install(follower, end, answer_error, epoch, task, cancelled)

    def _require_task(self, client_id: str | None, action: str) -> PathFollower:
        self._require_control(client_id)
        task, follower = self._task, self._follower
        if task is None or not task.active or follower is None:
            raise self._reject(f"{action}: no task is running", ModeError)
        return follower

    def pause_task(self, *, client_id: str | None = None) -> int:
        """Pause the running task: the arm slows down along its path and rests on it."""
        with self._lock:
            self._require_task(client_id, "pause").pause()
            return self._tick

    def resume_task(self, *, client_id: str | None = None) -> int:
        """Go on with a paused task from where it rests (refused under an e-stop)."""
        with self._lock:
            follower = self._require_task(client_id, "resume")
            self._require_unlatched("resuming a task")
            if self._task_cancel:
                raise self._reject("resume: the task is being cancelled", ModeError)
            follower.resume()
            return self._tick

    def cancel_task(self, *, client_id: str | None = None) -> int:
        """Stop the running task: the arm slows down along its path, rests on it, and
        robotic mode holds there."""
        with self._lock:
            self._require_task(client_id, "cancel").pause()
            self._task_cancel = True
            return self._tick

    def _end_task(self, note: str) -> None:
        """The task (if one runs) ends, saying why."""
        task = self._task
        if task is not None and task.active:
            self._task = replace(task, status="ended", note=note)

    def _update_task(self) -> None:
        """After a tick: the task's status and progress from its follower."""
        task, follower = self._task, self._follower
        if task is None or not task.active:
            return
        if follower is None:
            return
        done = max(0.0, follower.progress_ft - task.approach_ft)
        if self._task_cancel and follower.holding:
            self._task = replace(task, status="ended", progress_ft=done, note="cancelled")
            self._follower = None
            return
        if follower.arrived:
            status: TaskStatus = "finished"
        elif follower.paused:
            status = "paused" if follower.holding else "pausing"
        else:
            status = "approaching" if follower.progress_ft < task.approach_ft else "running"
        self._task = replace(task, status=status, progress_ft=min(done, task.length_ft))

    def _speeds(self) -> Speeds:
        return Speeds(self.settings.tcp_speed_ft_s, self.settings.tcp_acceleration_ft_s2)

    @contextlib.contextmanager
    def _planning_of(self, epoch: int, what: str) -> Iterator[None]:
        """While the plan of `epoch` is made and installed, the state says so (and the arm
        is not at rest); a newer plan takes the words over."""
        with self._lock:
            self._planning_what, self._planning_epoch = what, epoch
        try:
            yield
        finally:
            with self._lock:
                if self._planning_epoch == epoch:
                    self._planning_what = None

    @contextlib.contextmanager
    def _rejecting(self) -> Iterator[None]:
        """A plan refused says why in `state.rejected` (its own words, or the planner's)."""
        try:
            yield
        except EmmaError as error:
            self._rejected = getattr(error, "rejected", None) or str(error)
            raise

    def set_speed_scale(self, scale: float, *, client_id: str | None = None) -> int:
        """The operator's speed scale, `MIN_SPEED_SCALE` <= scale <= 1: multiplies the TCP
        speed limit (robotic) and the joint speeds (teleop, jog)."""
        with self._lock:
            self._require_control(client_id)
            scale = float(scale)
            if not (math.isfinite(scale) and MIN_SPEED_SCALE <= scale <= 1.0):
                raise self._reject(
                    f"speed scale must be from {MIN_SPEED_SCALE:g} to 1; got {scale:g}"
                )
            self._speed_scale = scale
            return self._tick

    def estop(
        self,
        reason: str = "operator",
        *,
        client_id: str | None = None,
        received_s: float | None = None,
    ) -> int:
        """Latched software e-stop, accepted from anyone: decelerate at the acceleration
        limits, then hold until `reset`.

        Takes no lock and waits for nothing: the request is latched by the next tick, before
        anything else it does. received_s: when the request arrived (clock time; default
        now), kept in the state as `estop_received_s`. Returns the tick after which it was
        asked (the first state that shows it comes later: `ControllerState.estopped`).
        """
        who = f" by {client_id}" if client_id else ""
        when = self._clock.now() if received_s is None else float(received_s)
        self._stops.request(f"e-stop ({reason}){who}", when)
        return self._tick

    def reset(self, *, client_id: str | None = None) -> int:
        """Clear a latched e-stop or fault once the arm is at rest. Motion does not restart
        (the mode stays "stopped"); targets are re-seeded at where the arm is. After a fault
        the commanded angles are re-seeded at the measured ones."""
        with self._lock:
            self._require_control(client_id)
            if self._stops.pending:
                raise ModeError("an e-stop is being latched; reset once the arm is at rest")
            if not at_rest(self._dq11, self._dq_measured):
                raise ModeError(
                    "the arm is still stopping (the state says at_rest: false); reset once "
                    "it is at rest"
                )
            if self._stops.fault is not None:
                self._q11 = np.clip(
                    self._reduce(self._q_measured), self._limiter.lower, self._limiter.upper
                )
                self._margins = None
            self._epoch += 1
            self._stops.clear()
            self._joint_targets = self._q11.copy()
            self._target_ft = None
            self._follower = None
            return self._tick

    def set_ik(self, ik: TableIK | None, *, why_none: str | None = None) -> int:
        """Use another IK table (only when stopped and at rest). With `ik` None, robotic
        targets are refused, saying `why_none`."""
        with self._lock:
            self._require_at_rest("the IK table")
            self._epoch += 1
            self._ik = ik
            self._no_ik = why_none
            return self._tick

    def set_model(self, model: Model, ik: TableIK | None, *, why_none: str | None = None) -> int:
        """Run another world: `model` (the same arm and tank, other contents) with its IK
        table, or None (robotic targets refused, saying `why_none`), only when stopped at
        rest. The limiter is rebuilt on the new contents. Refused (`CommandError`, nothing
        changes) when the arm where it stands is nearer the new contents than the legal
        clearance: the model would then forbid every move out."""
        if model.arm != self.model.arm or model.tank.radius_ft != self.model.tank.radius_ft:
            raise ConfigurationError("set_model changes the tank's contents only, not the arm")
        with self._lock:
            self._require_at_rest("the world")
            c = clearance_of(model, self._expand(self._q11))
            legal = model.arm.tank_clearance_ft
            if float(c.tank_ft) < legal:
                link = LINK_NAMES[int(c.tank_link)]
                surface = surface_name(model.tank, int(c.tank_surface))
                raise self._reject(
                    f"the arm where it stands would be {float(c.tank_ft):.2f} ft from the "
                    f"{surface} ({link}; legal {legal:.2f} ft): the world is unchanged; "
                    "move the arm clear first, or place the object elsewhere"
                )
            self._epoch += 1
            self.model = model
            self._limiter = Limiter(model, self.dt, self.settings.limiter)
            self._margins = None
            self._ik = ik
            self._no_ik = why_none
            self._target_ft = None
            self._follower = None
            return self._tick

    def _require_at_rest(self, what: str) -> None:
        if self._mode != "stopped" or not at_rest(self._dq11, self._dq_measured):
            raise ModeError(f"{what} can change only when the arm is stopped at rest")

    # ------------------------------------------------------------------ one tick

    def step(self) -> ControllerState:
        """One tick at `clock.now()`: request, limiter, plant, fault checks, publish."""
        started = time.perf_counter()
        with self._lock:
            now = self._clock.now()
            self._last_tick_time = now
            self._tick += 1
            # First of all: an e-stop asked for since the last tick.
            latched = self._stops.latch()
            if latched:
                if self._mode != "stopped":
                    self._enter_mode("stopped")
                self._epoch += latched
            period = self._health.period(now, self._tick)
            self._watch_links(now)
            if self._margins is None:
                self._margins = self._limiter.margins(self._q11)
            request, notes = self._request(now)
            limited = self._limiter.apply(self._q11, self._dq11, request, margins_now=self._margins)
            self._q11, self._dq11 = limited.q11, limited.dq11
            self._margins = limited.margins_ft
            if self._follower is not None:
                self._follower.advance(limited.q11)
                self._update_task()
            if self._follower is not None:
                if self._follower.arrived and not self._dq11.any():
                    self._follower = None  # arrived: hold there, the target stays shown
                elif self._follower.failure is not None or self._follower.stalled:
                    where = self._follower.progress_ft
                    self._rejected = self._follower.failure or (
                        f"path given up {where:.2f} ft along its "
                        f"{self._follower.length_ft:.2f} ft: the limits hold the arm there"
                    )
                    self._end_task(f"given up: {self._rejected}")
                    self._follower = None  # robotic mode holds: set another target
            q_commanded = self._expand(self._q11)
            previous = self._q_measured
            self._q_measured = np.asarray(self._plant.update(q_commanded, self.dt), dtype=float)
            dq_measured = (self._q_measured - previous) / self.dt
            self._dq_measured = dq_measured
            error = np.abs(q_commanded - self._q_measured)
            worst = int(np.argmax(error))
            if error[worst] > self.settings.following_error_rad and self._stops.fault is None:
                self._stops.latch_fault(
                    f"following error: {JOINT_NAMES[worst]} is "
                    f"{math.degrees(error[worst]):.2f} deg from its command (limit "
                    f"{math.degrees(self.settings.following_error_rad):.2f} deg)"
                )
                if self._mode != "stopped":
                    self._enter_mode("stopped")
            state = self._build_state(
                now,
                (*notes, *limited.limits),
                dq_measured,
                float(error[worst]),
                started=started,
                period=period,
            )
            self._health.record(self._tick, period, state.tick_duration_s)
            self._state = state
            for mailbox in self._mailboxes:
                mailbox.put(state)
        return state

    def _watch_links(self, now: float) -> None:
        """The operator's and the station's watchdogs: a controlled stop when silent."""
        lost = self._watchdogs.operator_silent(now)
        if lost is not None:
            self._controlled_stop(lost)
        lost = self._watchdogs.link_silent(now, moving=self._mode != "stopped")
        if lost is not None:
            self._controlled_stop(lost)

    def _request(self, now: float) -> tuple[np.ndarray, tuple[str, ...]]:
        """The velocity (11,) rad/s the mode asks for, and notes for the state."""
        zero = np.zeros(N_INDEPENDENT)
        if self._mode == "stopped":
            return zero, ()
        if self._mode == "teleop":
            if self._jog is not None:
                if now - self._jog_time > self.settings.jog_timeout_s:
                    return zero, ()
                v = self._jog.copy()
                ratio = float(np.max(np.abs(v) / self._speed_limits()))
                return (v / ratio if ratio > 1.0 else v), ()
            limiter = self._limiter
            v = slew_velocity(
                self._q11,
                self._joint_targets,
                self._speed_limits(),
                limiter.acceleration_limits,
                self.dt,
            )
            return v, ()
        if self._follower is None:
            return zero, ()
        assert self._margins is not None
        return self._follower.request(self._q11, self._dq11, self._speed_scale, self._margins)

    def _speed_limits(self) -> np.ndarray:
        return self._limiter.velocity_limits * self._speed_scale

    def _stop_reasons(self, now: float) -> tuple[str, ...]:
        reasons = self._stops.reasons()
        if (
            self._mode == "teleop"
            and self._jog is not None
            and now - self._jog_time > self.settings.jog_timeout_s
        ):
            reasons.append(
                f"jog stream stale: no update for {self.settings.jog_timeout_s:g} s, holding"
            )
        return tuple(reasons)

    def _build_state(
        self,
        now: float,
        limits: tuple[str, ...],
        dq_measured: np.ndarray,
        following_error: float,
        *,
        started: float | None = None,
        period: float = 0.0,
    ) -> ControllerState:
        q_commanded = self._expand(self._q11)
        both = self.model.chain_points(np.stack([self._q_measured, q_commanded]))
        tank = float(tank_clearances(self.model, both[0]))
        self_ft = float(pair_clearances(self.model, both[0]).min())
        follower = self._follower
        targets = self._joint_targets if self._mode == "teleop" else self._q11
        jog = self._jog if self._mode == "teleop" else None
        # One measurement of the tick's computing time, its state included, serves the
        # state, the worst so far and the timing log, so that they always agree.
        duration = 0.0 if started is None else time.perf_counter() - started
        self._health.computed(duration)
        return ControllerState(
            tick=self._tick,
            time_s=now,
            mode=self._mode,
            q_commanded=_read_only(q_commanded),
            q_measured=_read_only(self._q_measured),
            dq_commanded=_read_only(self._expand(self._dq11)),
            dq_measured=_read_only(dq_measured),
            q11_commanded=_read_only(self._q11),
            joint_targets=_read_only(targets),
            tcp_ft=_read_only(both[0, -1]),
            tcp_commanded_ft=_read_only(both[1, -1]),
            target_ft=None if self._target_ft is None else _read_only(self._target_ft),
            ik_error_ft=self._ik_error_ft,
            jog=None if jog is None else _read_only(jog),
            speed_scale=self._speed_scale,
            limits=limits,
            stop_reasons=self._stop_reasons(now),
            estopped=self._stops.estop is not None,
            estop_received_s=self._stops.estop_received,
            fault=self._stops.fault,
            operator=self._watchdogs.operator,
            tank_clearance_ft=tank,
            self_clearance_ft=self_ft,
            path_ft=None if follower is None else follower.preview_ft,
            path_length_ft=None if follower is None else follower.length_ft,
            path_progress_ft=None if follower is None else follower.progress_ft,
            following_error_rad=following_error,
            rejected=self._rejected,
            task=self._task,
            planning=self._planning_what,
            tick_duration_s=duration,
            tick_period_s=period,
            late_ticks=self._health.late_ticks,
            missed_ticks=self._health.missed_ticks,
            worst_tick_s=self._health.worst_tick_s,
            worst_period_s=self._health.worst_period_s,
        )


__all__ = [
    "HOME_Q11_DEG",
    "MODES",
    "CancelledCommandError",
    "CommandError",
    "ControlHeldError",
    "Controller",
    "ControllerSettings",
    "ControllerState",
    "Mode",
    "ModeError",
    "OutOfWorkspaceError",
    "StalePlanError",
    "TaskState",
    "TickTiming",
    "home_q",
]
