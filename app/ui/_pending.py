"""Commands that wait for Go: a far robotic target, a large joint move, or any target in
Preview mode. The operator sees what it would do (the ghost arm at its end, the path, the
figures in a line) before anything moves; *Go* sends it, *Cancel* drops it.

    pending = target_pending(preview, owner="browser-3", ghost_q=q)     # from emma.motion.preview
    pending.text     # "12.30 ft (13.05 ft of path), about 18 s; mast_roll turns 31.4 deg"
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from emma.arm.spec import INDEPENDENT_JOINT_NAMES, INDEPENDENT_OF_JOINT
from emma.motion.preview import PlanPreview


@dataclass(frozen=True, eq=False)
class Pending:
    """A command that waits for *Go* from browser `owner`.

    kind: "target" (target_ft (3,) ft) or "joints" (joints_rad {name: rad}). ghost_q: (20,)
    the arm where the command ends. path_ft: (M, 3) the robotic path, or None. text: the
    figures, one short line.
    """

    kind: Literal["target", "joints"]
    owner: str
    ghost_q: np.ndarray
    text: str
    target_ft: np.ndarray | None = None
    joints_rad: dict[str, float] | None = None
    path_ft: np.ndarray | None = None


def target_pending(preview: PlanPreview, *, owner: str, ghost_q: np.ndarray) -> Pending:
    """A robotic target's pending command, with its preview's figures."""
    where = "" if preview.reaches_target else " (to the nearest reachable point)"
    text = (
        f"{preview.distance_ft:.2f} ft{where} ({preview.length_ft:.2f} ft of path), about "
        f"{_seconds(preview.duration_s)}; {preview.largest_joint} turns "
        f"{math.degrees(preview.largest_motion_rad):.1f} deg"
    )
    return Pending(
        kind="target",
        owner=owner,
        ghost_q=np.asarray(ghost_q, dtype=float),
        text=text,
        target_ft=np.asarray(preview.end_ft, dtype=float),
        path_ft=np.asarray(preview.path_ft, dtype=float),
    )


def joint_pending(
    *,
    owner: str,
    q11: np.ndarray,
    joints_rad: dict[str, float],
    v_max: np.ndarray,
    a_max: np.ndarray,
) -> Pending:
    """A teleop move of some joints from `q11` (11,) rad: the arm at its end, and how far
    and about how long (each joint slews at its limits; all arrive by the slowest)."""
    end = np.asarray(q11, dtype=float).copy()
    for name, value in joints_rad.items():
        end[INDEPENDENT_JOINT_NAMES.index(name)] = value
    change = np.abs(end - np.asarray(q11, dtype=float))
    largest = int(np.argmax(change))
    duration = max(
        _slew_s(float(d), float(v), float(a)) for d, v, a in zip(change, v_max, a_max, strict=True)
    )
    start = math.degrees(float(q11[largest]))
    goal = math.degrees(float(end[largest]))
    text = (
        f"{INDEPENDENT_JOINT_NAMES[largest]} {start:.1f} -> {goal:.1f} deg "
        f"({goal - start:+.1f}), about {_seconds(duration)}"
    )
    return Pending(
        kind="joints",
        owner=owner,
        ghost_q=end[list(INDEPENDENT_OF_JOINT)],
        text=text,
        joints_rad=dict(joints_rad),
    )


def _slew_s(distance: float, v: float, a: float) -> float:
    """Rest to rest over `distance` at most `v`, accelerating at `a` (a trapezoid)."""
    if distance <= 0:
        return 0.0
    if distance >= v * v / a:
        return distance / v + v / a
    return 2.0 * math.sqrt(distance / a)


def _seconds(t: float) -> str:
    return f"{t:.1f} s" if t < 10 else f"{t:.0f} s"


__all__ = ["Pending", "joint_pending", "target_pending"]
