"""Exact discrete symmetries of the arm: configurations that reach the same TCP legally.

A small mutation can never carry a configuration onto its symmetric twin, so two
neighbouring nodes of a table that land on twins differ by a large joint step although
each is a fine solution. The trainer's co-evolution offers every node its twins (SPEC
section 6 asks for close neighbours; these moves make that reachable). On the positioning
joints `q10` (rad):

- **wrist flip**: ``Rz(roll + pi) . Ry(-pitch) = Rz(roll) . Ry(pitch) . Rz(pi)``, and a
  turn of the gripper about its own axis moves neither the TCP nor any capsule. So
  (wrist_roll -/+ pi, -wrist_pitch) has the same chain points, clearances and TCP exactly.
  The roll's range is a whole turn (-180 .. 180 deg) and the pitch's is symmetric, so the
  twin is always within the limits. Valid for any tank.
- **mirror** in the vertical plane through the tank's axis at azimuth `plane_rad`:
  pitches unchanged, yaws and wrist roll negated, mast reflected (``2 plane - mast``; on a
  plane table the mast and the plane are both 0). The chain points are mirrored, so the
  TCP of a target on that plane keeps its distance, and the clearances are unchanged when
  the tank is axisymmetric: no obstacles (`mirror_preserves_legality`).

Shapes lead: `q10` is `(..., 10)`.
"""

from __future__ import annotations

import math

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import INDEPENDENT_JOINT_NAMES

MAST = INDEPENDENT_JOINT_NAMES.index("mast_roll")
WRIST_ROLL = INDEPENDENT_JOINT_NAMES.index("wrist_roll")
WRIST_PITCH = INDEPENDENT_JOINT_NAMES.index("wrist_pitch")
YAWS = tuple(INDEPENDENT_JOINT_NAMES.index(name) for name in ("stage4_yaw", "stage5_yaw"))
PLANE_JOINTS = (*YAWS, WRIST_ROLL)
"""The joints that take the arm out of its plane (zero: the arm is in the plane)."""


def flip_wrist(q10: np.ndarray) -> np.ndarray:
    """The wrist-flip twin `(..., 10)`: roll half a turn (towards 0), pitch negated."""
    twin = np.array(q10, dtype=np.float64, copy=True)
    roll = twin[..., WRIST_ROLL]
    twin[..., WRIST_ROLL] = np.where(roll > 0.0, roll - math.pi, roll + math.pi)
    twin[..., WRIST_PITCH] = -twin[..., WRIST_PITCH]
    return twin


def mirror(q10: np.ndarray, plane_rad: float | np.ndarray = 0.0) -> np.ndarray:
    """The mirror twin `(..., 10)` in the vertical plane at azimuth `plane_rad` (`(...)`)."""
    twin = np.array(q10, dtype=np.float64, copy=True)
    twin[..., PLANE_JOINTS] = -twin[..., PLANE_JOINTS]
    twin[..., MAST] = 2.0 * np.asarray(plane_rad) - twin[..., MAST]
    return twin


def mirror_preserves_legality(model: Model) -> bool:
    """True when the mirror keeps every clearance: the tank is empty (axisymmetric)."""
    return model.tank.is_empty


def twins(
    q10: np.ndarray, plane_rad: float | np.ndarray = 0.0, *, with_mirror: bool = True
) -> np.ndarray:
    """`q10` and its symmetric twins `(..., K, 10)`: K = 4 (itself, flip, mirror, mirror of
    flip) with the mirror, else 2 (itself, flip)."""
    flipped = flip_wrist(q10)
    members = [np.asarray(q10, dtype=np.float64), flipped]
    if with_mirror:
        members += [mirror(q10, plane_rad), mirror(flipped, plane_rad)]
    return np.stack(members, axis=-2)
