"""Planning what the controller will follow: a robotic target's path, or a task's (a sweep:
an approach, then its raster), checked before anything moves.

Pure functions of the table IK, the limiter and the commanded state, so that they run
wherever planning may take its time: the caller's thread (`LocalPlanning`, the default),
or a planner process beside the controller's (`app.control.planner`), whose plans come back
pickled with their table IK named, not copied (`emma.ik.table_ik.TableIK.share`). The controller
installs a plan only if nothing made it stale meanwhile.

    follower, error = follow_target(ik, limiter, model, target_ft, q11, dq11, speeds)
    plan = follow_sweep(ik, limiter, model, points_ft, q11, dq11, speeds)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, NamedTuple, Protocol

import numpy as np

from emma.arm.clearance import clearance as clearance_of
from emma.arm.spec import INDEPENDENT_OF_JOINT
from emma.errors import CommandError, ConfigurationError, EmmaError, OutOfWorkspaceError
from emma.motion.follower import PathFollower
from emma.motion.paths import JoinedPath, PolylinePath
from emma.motion.sweep import gripper_down

if TYPE_CHECKING:
    from emma.arm.model import Model
    from emma.ik.table_ik import TableIK
    from emma.motion.limiter import Limiter

APPROACH_LIFTS_FT = (0.0, 2.0, 4.0, 6.0, 8.0)
"""How far above a sweep's first point its approach may end, to go straight down from
there, where no path to the point itself keeps the arm clear of the waste."""

TaskStatus = Literal["approaching", "running", "pausing", "paused", "finished", "ended"]


@dataclass(frozen=True)
class TaskState:
    """A task the arm runs in robotic mode (a sweep): its path after an approach to its
    first point. status: approaching (the way to its first point), running, pausing
    (slowing down along the path), paused (at rest on it), finished, or ended (stopped,
    cancelled, given up, or replaced: `note` says which and why). progress_ft, length_ft:
    along the task itself; approach_ft: the approach's length."""

    kind: str
    status: TaskStatus
    progress_ft: float
    length_ft: float
    approach_ft: float
    note: str | None = None

    @property
    def active(self) -> bool:
        return self.status not in ("finished", "ended")


class Speeds(NamedTuple):
    """The TCP's speed and acceleration limits a plan is followed at (ft/s, ft/s²)."""

    tcp_speed_ft_s: float
    tcp_acceleration_ft_s2: float


class TargetPlan(NamedTuple):
    """A robotic target's plan: its follower, and the IK's error at the target (ft)."""

    follower: PathFollower
    answer_error_ft: float


class TaskPlan(NamedTuple):
    """A task's plan: its follower, the IK's error at its first point (ft), the task's
    state as it starts, and where it ends (3,) ft."""

    follower: PathFollower
    answer_error_ft: float
    task: TaskState
    end_ft: np.ndarray


Planner = Callable[..., PathFollower]
"""Plans a path and its follower from the commanded state (`PathFollower.plan`)."""


def _point(p: np.ndarray) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) ft"


def _refusal(message: str, nearest: np.ndarray, reason: str) -> OutOfWorkspaceError:
    return OutOfWorkspaceError(message, nearest_ft=nearest, reason=reason)


def follow_target(
    ik: TableIK,
    limiter: Limiter,
    model: Model,
    target: np.ndarray,
    q11: np.ndarray,
    dq11: np.ndarray,
    speeds: Speeds,
    planner: Planner = PathFollower.plan,
) -> TargetPlan:
    """Solve and plan a robotic target from the commanded state `(q11, dq11)`.

    Raises `OutOfWorkspaceError` (out of reach, a path where the IK is off, no way round
    the contents) and the planner's own errors (their message begins "no path to the
    target: " once the controller says it); nothing is planned then."""
    answer = ik.solve(target[None])
    if not bool(answer.ok[0]):
        nearest = np.asarray(answer.nearest_ft[0], dtype=float)
        reason = str(answer.reason[0])
        if reason == "out of workspace":
            # The nearest point the operator is offered must be the nearest (one target,
            # refused: worth a tenth of a second of search beyond the continuation's).
            nearest = ik.nearest_answered(target, nearest)
        where = _point(target)
        if reason == "out of workspace":
            why = f"is out of the workspace; the nearest reachable point is {_point(nearest)}"
        else:
            why = f"is refused by the table IK ({reason}, {answer.error_ft[0] * 12:.2f} in)"
        raise _refusal(f"target {where} {why}; nothing moved", nearest, reason)
    try:
        follower = planner(
            ik,
            limiter,
            q11=q11,
            dq11=dq11,
            target_ft=target,
            tcp_speed_ft_s=speeds.tcp_speed_ft_s,
            tcp_acceleration_ft_s2=speeds.tcp_acceleration_ft_s2,
            ik_error_ft=float(answer.error_ft[0]),
        )
    except EmmaError as error:
        error.rejected = f"no path to the target: {error}"  # type: ignore[attr-defined]
        raise
    path_error = float(getattr(follower.path, "max_error_ft", 0.0))
    if path_error > ik.tolerance_ft:
        # Never a silent wrong pose: the TCP would leave the path there.
        raise _refusal(
            f"the path to target {_point(target)} passes where the table IK is "
            f"{path_error * 12:.2f} in off (allowed {ik.tolerance_ft * 12:.2f} "
            "in); nothing moved (a finer table, or another target)",
            target,
            "path error above tolerance",
        )
    path = follower.path
    clearance = float(getattr(path, "min_tank_clearance_ft", math.inf))
    legal = model.arm.tank_clearance_ft
    if clearance < legal and not model.tank.is_empty:
        # No way round the tank's contents: say where the arm would come too near.
        q = np.asarray(path.waypoints_q)
        c = clearance_of(model, q)
        worst = int(np.argmin(c.tank_ft))
        raise _refusal(
            f"no way round to target {_point(target)}: along every path the planner "
            f"found, the arm comes within {clearance:.2f} ft (legal {legal:.2f} ft): "
            f"{c.describe(model.tank, (worst,))} near {_point(path.waypoints_ft[worst])}; "
            "nothing moved (another target, or a table trained for this world)",
            target,
            "no way round the contents",
        )
    return TargetPlan(follower, float(answer.error_ft[0]))


def _approach(
    ik: TableIK,
    limiter: Limiter,
    model: Model,
    points: np.ndarray,
    q11: np.ndarray,
    dq11: np.ndarray,
    speeds: Speeds,
    planner: Planner,
) -> tuple[PathFollower, float, np.ndarray]:
    """A way to a task's first point: planned to it, or, where no plan keeps the arm
    clear that low (near the waste), to a point above it and then straight down (the
    descent's points, served by the table, come back: they start the task's path). The
    lowest that works; the refusal of the plan to the point itself else."""
    first = points[0]
    refusal: EmmaError | None = None
    for lift in APPROACH_LIFTS_FT:
        above = first + np.array([0.0, 0.0, lift])
        descent = np.linspace(above, first, max(2, math.ceil(lift / 0.25) + 1))[:-1]
        if lift and not bool(np.all(ik.solve(descent).ok)):
            continue
        try:
            follower, error = follow_target(ik, limiter, model, above, q11, dq11, speeds, planner)
        except EmmaError as error:
            refusal = refusal or error
            continue
        return follower, error, descent.reshape(-1, 3)
    assert refusal is not None
    raise refusal


def follow_sweep(
    ik: TableIK,
    limiter: Limiter,
    model: Model,
    points: np.ndarray,
    q11: np.ndarray,
    dq11: np.ndarray,
    speeds: Speeds,
    planner: Planner = PathFollower.plan,
) -> TaskPlan:
    """Plan a sweep: a path from the commanded state to the first of `points` `(N, 3)` ft,
    then along the points (straight between them, the gripper turned down where the arm
    allows), checked against the table's tolerance and the legal clearance. Raises
    `OutOfWorkspaceError` or `CommandError` saying why; nothing is planned then."""
    approach, answer_error, descent = _approach(
        ik, limiter, model, points, q11, dq11, speeds, planner
    )
    try:
        task_path = PolylinePath(
            ik,
            np.concatenate([descent, points]),
            np.asarray(q11)[list(INDEPENDENT_OF_JOINT)],
            turn=gripper_down,
        )
    except ConfigurationError as error:
        raise CommandError(f"sweep refused: {error}; nothing moved") from None
    if task_path.max_error_ft > ik.tolerance_ft:
        raise CommandError(
            f"sweep refused: the table IK is {task_path.max_error_ft * 12:.2f} in off "
            f"along it (allowed {ik.tolerance_ft * 12:.2f} in); nothing moved"
        )
    legal = model.arm.tank_clearance_ft
    if task_path.min_tank_clearance_ft < legal:
        raise CommandError(
            f"sweep refused: along it the arm comes within "
            f"{task_path.min_tank_clearance_ft:.2f} ft of the tank or its contents (legal "
            f"{legal:.2f} ft); nothing moved (a higher standoff, or another region)"
        )
    joined = JoinedPath(approach.path, task_path)
    follower = PathFollower(
        joined,
        limiter,
        tcp_speed_ft_s=speeds.tcp_speed_ft_s,
        tcp_acceleration_ft_s2=speeds.tcp_acceleration_ft_s2,
        sdot_ft_s=approach.sdot_ft_s,
        ik_error_ft=answer_error,
        tolerance_ft=ik.tolerance_ft,
    )
    down_ft = float(
        np.linalg.norm(np.diff(np.concatenate([descent, points[:1]]), axis=0), axis=1).sum()
    )
    approach_ft = joined.split_ft + down_ft
    task = TaskState("sweep", "approaching", 0.0, joined.length_ft - approach_ft, approach_ft)
    return TaskPlan(follower, answer_error, task, points[-1])


PlanKind = Literal["target", "sweep"]


class Planning(Protocol):
    """Where plans are made (the controller calls it with no lock held). kind "target":
    `goal` is a target `(3,)` ft and the plan a `TargetPlan`; "sweep": `goal` is the
    sweep's points `(N, 3)` ft and the plan a `TaskPlan`."""

    def plan(
        self,
        kind: PlanKind,
        ik: TableIK,
        limiter: Limiter,
        model: Model,
        goal: np.ndarray,
        q11: np.ndarray,
        dq11: np.ndarray,
        speeds: Speeds,
    ) -> TargetPlan | TaskPlan: ...


class LocalPlanning:
    """Plans made in the caller's thread. planner: `PathFollower.plan` or a stand-in
    (tests make it slow on purpose)."""

    def __init__(self, planner: Planner | None = None) -> None:
        self.planner: Planner = planner if planner is not None else PathFollower.plan

    def plan(
        self,
        kind: PlanKind,
        ik: TableIK,
        limiter: Limiter,
        model: Model,
        goal: np.ndarray,
        q11: np.ndarray,
        dq11: np.ndarray,
        speeds: Speeds,
    ) -> TargetPlan | TaskPlan:
        follow = follow_target if kind == "target" else follow_sweep
        return follow(ik, limiter, model, goal, q11, dq11, speeds, self.planner)
