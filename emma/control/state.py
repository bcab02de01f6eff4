"""The controller's settings and the state it publishes every tick, with the numbers they
share: the modes, the home configuration, the smallest speed scale, what is at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import INDEPENDENT_OF_JOINT
from emma.errors import ConfigurationError
from emma.motion.limiter import LimiterSettings
from emma.motion.planning import TaskState

if TYPE_CHECKING:
    pass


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
    servo_timeout_s: a servo command (robotic mode's TCP jog) lapses this long after it
      came unless it is refreshed: the dead-man; the jog decelerates to rest.
    servo_acceleration_ft_s2: how fast a servo jog's TCP speeds up and slows down.
    operator_timeout_s: the controlling browser silent this long: controlled stop.
    following_error_rad: commanded minus measured beyond this on any joint: fault.
    feedback_timeout_s: no fresh feedback from the drives for this long: the drive link
      is lost (a fault: the arm stops, motion is refused until the link is back and a
      reset is made).
    plant_lag_s: time constant of the default simulated plant.
    link_timeout_s: with a value, `link_heartbeat` must come at least this often while the
      arm may move, or it makes a controlled stop (None: no link is watched).
    late_tick_s: a tick whose period since the previous one exceeds this is late (counted,
      logged).
    """

    tcp_speed_ft_s: float = 0.75
    tcp_acceleration_ft_s2: float = 0.5
    jog_timeout_s: float = 0.25
    servo_timeout_s: float = 0.2
    servo_acceleration_ft_s2: float = 1.0
    operator_timeout_s: float = 1.0
    following_error_rad: float = math.radians(5.0)
    feedback_timeout_s: float = 0.035
    plant_lag_s: float = 0.05
    link_timeout_s: float | None = None
    late_tick_s: float = 0.030
    limiter: LimiterSettings = field(default_factory=LimiterSettings)

    def __post_init__(self) -> None:
        positive = (
            self.tcp_speed_ft_s,
            self.tcp_acceleration_ft_s2,
            self.jog_timeout_s,
            self.servo_timeout_s,
            self.servo_acceleration_ft_s2,
            self.operator_timeout_s,
            self.following_error_rad,
            self.feedback_timeout_s,
            self.late_tick_s,
            *(() if self.link_timeout_s is None else (self.link_timeout_s,)),
        )
        if not all(math.isfinite(v) and v > 0 for v in positive):
            raise ConfigurationError(
                "controller speeds, time-outs, tick thresholds and following error must be "
                "finite and > 0"
            )


@dataclass(frozen=True, eq=False)
class DriveReport:
    """What the drives said on a tick (`ControllerState.drive`).

    kind: "sim" or "opcua". link: None while the link is up, else why it is down.
    round_trip_s: the last setpoint-to-feedback round trip (None on "sim" or before one).
    enabled, brakes: the drives follow their setpoints; a brake is engaged.
    counter, clock_s: the drive controller's heartbeat counter and clock.
    faults: (joint, what) for each drive whose fault word is set.
    stopped_why: why the drive controller stopped the arm by itself, or "".
    following_error_rad: (20,) measured minus commanded (the setpoint acknowledged).
    """

    kind: str
    link: str | None
    round_trip_s: float | None
    enabled: bool
    brakes: bool
    counter: int
    clock_s: float
    faults: tuple[tuple[str, str], ...]
    stopped_why: str
    following_error_rad: np.ndarray


class ServoAnswer(NamedTuple):
    """What `Controller.servo` answers: the tick after which the command holds, and the
    number of the jog it belongs to."""

    tick: int
    jog: int


@dataclass(frozen=True, eq=False)
class ServoState:
    """A servo jog of robotic mode (`ControllerState.servo`): the running one, or the last.

    jog: its number since the controller started (1, 2, ...). frame: of its latest command.
    commanded_ft_s: (3,) the operator's velocity in the tank frame (zero once let go or
      lapsed); velocity_ft_s: (3,) the TCP velocity the jog gives now.
    gripper_rad_s: the commanded opening rate of the jaws.
    start_ft, tcp_ft: (3,) where the jog began and where its TCP is now (commanded).
    travelled_ft: feet of TCP travel so far. messages: commands received.
    held: what slows or stops it now (the edge of the workspace, the tank, a seam, a limit),
      or None. ended: why it ended (None while it runs). started_s, ended_s: clock times.
    """

    jog: int
    frame: str
    commanded_ft_s: np.ndarray
    velocity_ft_s: np.ndarray
    gripper_rad_s: float
    start_ft: np.ndarray
    tcp_ft: np.ndarray
    travelled_ft: float
    messages: int
    held: str | None
    ended: str | None
    started_s: float
    ended_s: float | None

    @property
    def active(self) -> bool:
        """The jog runs (moving, or held by a fresh command)."""
        return self.ended is None

    def __setstate__(self, values: dict[str, object]) -> None:
        _read_only_values(values)
        self.__dict__.update(values)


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
    drive: what the drives said (`DriveReport`), or None before their first feedback.
    servo: robotic mode's servo jog, running or the last one (`ServoState`), or None.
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
    drive: DriveReport | None = None
    servo: ServoState | None = None

    def __setstate__(self, values: dict[str, object]) -> None:
        _read_only_values(values)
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


def _read_only_values(values: dict[str, object]) -> None:
    """Unpickled arrays come back writable: a state stays read-only across processes."""
    for value in values.values():
        if isinstance(value, np.ndarray):
            value.flags.writeable = False


def _point(p: np.ndarray) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) ft"


def _read_only(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out
