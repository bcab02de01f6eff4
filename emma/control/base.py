"""The controller's state and what every part of it shares (`ControllerBase`): see
`emma.control.controller`.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from emma.arm.clearance import pair_clearances, tank_clearances
from emma.arm.model import Model
from emma.arm.spec import (
    INDEPENDENT_JOINT_NAMES,
    INDEPENDENT_OF_JOINT,
    JOINT_NAMES,
    N_INDEPENDENT,
    N_JOINTS,
)
from emma.control.clock import Clock, RealClock
from emma.control.health import TickHealth
from emma.control.mailbox import Mailbox
from emma.control.stops import Stops
from emma.control.watchdogs import Watchdogs
from emma.drive.link import Drive, Feedback, describe_fault
from emma.drive.plant import Plant, SimulatedPlant
from emma.drive.sim import SimDrive
from emma.drive.watch import LINK_LOST, DriveWatch, WatchSettings
from emma.errors import (
    CommandError,
    ConfigurationError,
    EmmaError,
    ModeError,
    NonFiniteError,
    OutOfWorkspaceError,
    ShapeError,
)
from emma.motion.follower import PathFollower
from emma.motion.limiter import Limiter
from emma.motion.planning import LocalPlanning, Planning, TaskState, TaskStatus
from emma.motion.servo import ServoJog

if TYPE_CHECKING:
    from emma.ik.table_ik import TableIK

from emma.control.state import (
    ControllerSettings,
    ControllerState,
    DriveReport,
    Mode,
    ServoState,
    _read_only,
    home_q,
)

# ---------------------------------------------------------------------- the controller


class ControllerBase:
    """The controller's state and what every part of it shares (a part of `Controller`):
    construction, the checks of commands, mode changes and the task's bookkeeping, and
    the state each tick publishes."""

    def __init__(
        self,
        model: Model,
        ik: TableIK | None = None,
        *,
        clock: Clock | None = None,
        rate_hz: float = 50.0,
        plant: Plant | None = None,
        drive: Drive | None = None,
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
        if drive is not None and plant is not None:
            raise ConfigurationError("give a drive or a plant (a simulated drive), not both")
        if drive is None:
            drive = SimDrive(
                plant if plant is not None else SimulatedPlant(q0, lag_s=self.settings.plant_lag_s)
            )
        self._drive: Drive = drive
        self._drive.reset(self._expand(q11))
        self._drive_watch = DriveWatch(
            model,
            WatchSettings(
                feedback_timeout_s=self.settings.feedback_timeout_s,
                following_error_rad=self.settings.following_error_rad,
            ),
        )
        self._seq = 0
        self._feedback: Feedback | None = None
        self._link_lost: str | None = None  # why the drive link is down, while it is
        self._drive_acked = False  # the drives acknowledged a setpoint of this link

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
        self._servo: ServoJog | None = None  # robotic mode's servo jog, while one runs
        self._servo_state: ServoState | None = None  # the running jog's state, or the last
        self._jogs = 0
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

    def _controlled_stop(self, reason: str) -> None:
        if self._mode != "stopped":
            self._enter_mode("stopped")
            self._stops.note = reason

    def _enter_mode(self, mode: Mode) -> None:
        why = self._stops.latched()
        ended = "; ".join(["stopped", *why]) if mode == "stopped" else f"mode {mode!r}"
        self._end_task(ended)
        self._end_servo(ended)
        self._epoch += 1  # a plan in progress is stale now
        self._mode = mode
        self._stops.note = None
        self._jog = None
        self._follower = None
        self._target_ft = None
        self._ik_error_ft = None
        self._joint_targets = self._stop_point()

    def _end_task(self, note: str) -> None:
        """The task (if one runs) ends, saying why."""
        task = self._task
        if task is not None and task.active:
            self._task = replace(task, status="ended", note=note)

    def _servo_report(self, now: float, ended: str | None = None) -> None:
        """The running jog's state (`ServoState`) from its `ServoJog`; `ended` ends it."""
        jog, last = self._servo, self._servo_state
        if jog is None or last is None:
            return
        twist = jog.twist
        self._servo_state = ServoState(
            jog=last.jog,
            frame="tank" if twist is None else twist.frame,
            commanded_ft_s=_read_only(jog.wish_ft_s(now)),
            velocity_ft_s=_read_only(jog.velocity_ft_s),
            gripper_rad_s=jog.gripper_rate(now),
            start_ft=last.start_ft,
            tcp_ft=_read_only(jog.reference_ft),
            travelled_ft=jog.travelled_ft,
            messages=jog.messages,
            held=jog.held,
            ended=ended,
            started_s=last.started_s,
            ended_s=None if ended is None else now,
        )

    def _end_servo(self, why: str) -> None:
        """The servo jog (if one runs) ends, saying why."""
        if self._servo is not None:
            self._servo_report(self._clock.now(), why)
            self._servo = None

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
            drive=self._drive_report(),
            servo=self._servo_state,
        )

    def _drive_report(self) -> DriveReport | None:
        feedback = self._feedback
        if feedback is None:
            return None
        faults = tuple(
            (JOINT_NAMES[j], describe_fault(int(feedback.fault[j])))
            for j in np.flatnonzero(feedback.fault)
        )
        return DriveReport(
            kind=self._drive.kind,
            link=self._drive.link()
            or (
                None if self._link_lost is None else self._link_lost.removeprefix(f"{LINK_LOST}: ")
            ),
            round_trip_s=feedback.round_trip_s,
            enabled=feedback.enabled,
            brakes=feedback.brakes,
            counter=feedback.counter,
            clock_s=feedback.clock_s,
            faults=faults,
            stopped_why=feedback.stopped_why,
            following_error_rad=_read_only(self._drive_watch.following_error),
        )
