"""Where a browser's camera looks: the view presets, and the gripper camera.

    camera_pose("Side-on", q=state.q_measured, model=model)   # CameraPose(position, ...)
    gripper_camera(q, model)                                  # (wxyz, position) of the lens

Presets: *Overview* (the whole tank in frame), *Top* (straight down), *Side-on* (square to
the arm's vertical plane, which turns with the mast: the arm is never seen end-on), and
*Gripper close-up* (the TCP from a few feet, from the side). The gripper camera sits on the
wrist and looks along the gripper, as the camera of a tank arm does.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import viser.transforms as vtf

from emma.arm.model import Model

VIEWS = ("Overview", "Top", "Side-on", "Gripper close-up")
GRIPPER_FOV_RAD = math.radians(70.0)
"""The gripper camera's vertical field of view."""


class CameraPose(NamedTuple):
    """A camera: where it is, where it looks, which way is up (ft, world)."""

    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray


PANEL_SHIFT = 0.22
"""The control panel covers the right of the page: each preset looks a little to the right
of its subject (this fraction of the half-width of the view), so the subject sits left of
the middle, clear of the panel."""
_HALF_WIDTH = math.tan(math.radians(25.0)) * 1.6
"""Half the view's width per foot of distance (a 50-degree vertical field, a 16:10 page)."""


def camera_pose(view: str, *, q: np.ndarray, model: Model) -> CameraPose:
    """The camera of preset `view` for the arm at `q` (20,) rad (clear of the panel)."""
    pose = _subject_pose(view, q=q, model=model)
    sight = pose.look_at - pose.position
    right = np.cross(sight, pose.up)
    norm = float(np.linalg.norm(right))
    if norm < 1e-9:
        return pose
    shift = right / norm * PANEL_SHIFT * _HALF_WIDTH * float(np.linalg.norm(sight))
    return CameraPose(pose.position + shift, pose.look_at + shift, pose.up)


def _subject_pose(view: str, *, q: np.ndarray, model: Model) -> CameraPose:
    if view not in VIEWS:
        raise ValueError(f"view {view!r} is not one of {', '.join(VIEWS)}")
    tank = model.tank
    up = np.array([0.0, 0.0, 1.0])
    mast = float(q[0])
    along = np.array([math.cos(mast), math.sin(mast), 0.0])  # the arm's plane, outward
    square = np.array([-math.sin(mast), math.cos(mast), 0.0])  # square to that plane
    tcp = np.asarray(model.tcp(np.asarray(q, dtype=float)), dtype=float)
    if view == "Overview":
        middle = np.array([0.0, 0.0, tank.dome_apex_ft * 0.4])
        reach = 2.9 * max(tank.radius_ft, tank.dome_apex_ft)
        direction = np.array([1.0, -1.0, 0.75]) / math.sqrt(2.5625)
        return CameraPose(middle + reach * direction, middle, up)
    if view == "Top":
        height = 3.2 * tank.radius_ft
        return CameraPose(np.array([0.0, 0.0, height]), np.zeros(3), along)
    if view == "Side-on":
        reach = float(math.hypot(tcp[0], tcp[1]))
        middle = 0.5 * reach * along + np.array([0.0, 0.0, 0.5 * (tcp[2] + model.arm.z_top_ft)])
        distance = 2.0 * max(model.arm.z_top_ft - tcp[2], reach, 20.0)
        return CameraPose(middle + distance * square, middle, up)
    return CameraPose(tcp + 8.0 * square + np.array([0.0, 0.0, 3.0]) - 2.0 * along, tcp, up)


def gripper_camera(q: np.ndarray, model: Model) -> tuple[np.ndarray, np.ndarray]:
    """(wxyz, position) of the gripper camera: on the wrist, looking along the gripper
    (viser's camera convention: +z forward, +y down)."""
    frames = np.asarray(model.link_frames(np.asarray(q, dtype=float)))
    T = frames[-1]  # the gripper link: its local +z points to the TCP
    rotation = T[:3, :3]
    position = T[:3, 3]
    return vtf.SO3.from_matrix(rotation).wxyz, position


def side_on_stale(mast_now: float, mast_then: float | None, *, tolerance_rad: float) -> bool:
    """Whether a side-on camera placed at `mast_then` must turn for `mast_now`."""
    if mast_then is None:
        return True
    turn = (mast_now - mast_then + math.pi) % (2 * math.pi) - math.pi
    return abs(turn) > tolerance_rad
