"""The controller's state as the UI shows it: scene inputs, joint targets in degrees, the
path, the panel's view, steps of the target, and the banner of a lost controller.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from app.ui import _view
from app.ui._pending import Pending
from app.ui._view import Mode, StationView
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT

if TYPE_CHECKING:
    from app.control.port import ControllerHealth
    from emma.control.controller import ControllerState


# ---------------------------------------------------------------------- state adapters


@dataclass(frozen=True)
class _SceneInputs:
    q_rad: np.ndarray
    q_commanded_ghost: np.ndarray | None
    tcp_ft: np.ndarray
    target_ft: np.ndarray | None
    path_ft: np.ndarray | None
    status: Any


COMMANDED_GHOST_RAD = math.radians(1.0)
"""The commanded arm is drawn (a ghost) when a measured joint is further from it than this."""


def drive_words(state: ControllerState) -> str | None:
    """The drives in the panel's words: the link, its round trip, faults; None on the
    simulated drives while all is well."""
    drive = state.drive
    if drive is None:
        return None
    if drive.link is not None:
        return f"**DRIVE LINK LOST**: {drive.link}"
    kind = "OPC UA" if drive.kind == "opcua" else "simulated"
    parts = [f"{kind}, link up"]
    if drive.round_trip_s is not None:
        parts.append(f"round trip {drive.round_trip_s * 1e3:.1f} ms")
    if not drive.enabled:
        parts.append("disabled (brakes on)" if drive.brakes else "disabled")
    words = ", ".join(parts)
    if drive.faults:
        words += "; faults: " + "; ".join(f"{joint}: {what}" for joint, what in drive.faults)
    if drive.stopped_why:
        words += f"; stopped by the drives: {drive.stopped_why}"
    if drive.kind == "sim" and drive.enabled and not drive.faults:
        return None
    return words


def _scene_inputs(state: ControllerState) -> _SceneInputs:
    view = view_from_state(state, holder=None, table_name="")
    commanded = np.asarray(state.q_commanded, dtype=float)
    apart = float(np.max(np.abs(commanded - view.q_rad)))
    return _SceneInputs(
        q_rad=view.q_rad,
        q_commanded_ghost=commanded if apart > COMMANDED_GHOST_RAD else None,
        tcp_ft=view.tcp_ft,
        target_ft=view.target_ft,
        path_ft=path_points(state),
        status=view.arm_status,
    )


def joint_targets_deg(state: ControllerState) -> np.ndarray:
    """The 11 independent joint targets in degrees (the teleop sliders' values)."""
    return np.degrees(np.asarray(state.joint_targets, dtype=float))


def _target_key(target_ft: np.ndarray) -> tuple[float, ...]:
    """A target rounded to 1e-4 ft: the ghost is solved once per key."""
    return tuple(np.round(np.asarray(target_ft, dtype=float), 4))


def path_points(state: ControllerState) -> np.ndarray | None:
    """The planned path's waypoints (M, 3) ft, or None."""
    return None if state.path_ft is None else np.asarray(state.path_ft, dtype=float)


def view_from_state(
    state: ControllerState,
    *,
    holder: str | None,
    table_name: str,
    table_names: tuple[str, ...] = (),
    jobs: tuple[_view.JobView, ...] = (),
    workspace_note: str | None = None,
    edge_note: str | None = None,
    asking: tuple[str, ...] = (),
    controller_lost: str | None = None,
    pending: Pending | None = None,
    resync_sliders: bool = False,
) -> StationView:
    """The controller state in the UI's words and units."""
    mode: Mode = state.mode
    q_rad = np.asarray(state.q_measured, dtype=float)
    tcp = np.asarray(state.tcp_ft, dtype=float)
    target = None if state.target_ft is None else np.asarray(state.target_ft, dtype=float)
    if mode == "teleop":
        q11_deg = joint_targets_deg(state)
    else:
        q11_deg = np.degrees(q_rad[list(FIRST_JOINT_OF_INDEPENDENT)])
    limits = tuple(str(s) for s in state.limits)
    if workspace_note:
        limits = (*limits, workspace_note)
    return StationView(
        mode=mode,
        q_rad=q_rad,
        q11_deg=q11_deg,
        tcp_ft=tcp,
        target_ft=target,
        tcp_to_target_ft=None if target is None else float(np.linalg.norm(target - tcp)),
        ik_error_ft=state.ik_error_ft,
        speed_scale=float(state.speed_scale),
        estopped=bool(state.estopped),
        stopped_by=tuple(str(s) for s in state.stop_reasons),
        limits=limits,
        fault=state.fault,
        holder=holder,
        table_name=table_name,
        table_names=table_names,
        jobs=jobs,
        asking=asking,
        controller_lost=controller_lost,
        pending_text=None if pending is None else pending.text,
        pending_owner=None if pending is None else pending.owner,
        resync_sliders=resync_sliders,
        tank_clearance_ft=float(state.tank_clearance_ft),
        edge_note=edge_note,
        drive=drive_words(state),
    )


_LOGGED: set[str] = set()


def log_once(message: str) -> None:
    """Print a UI problem once (a page that cannot render would say it 3 times a second)."""
    if message not in _LOGGED:
        _LOGGED.add(message)
        print(f"emma ui: {message}", file=sys.stderr)


def step_point(base_ft: np.ndarray, axis: str, step_ft: float) -> np.ndarray:
    """`base_ft` (3,) moved `step_ft` along x, y, z, radially from the mast, or along the
    arc round the mast at its radius ("around the mast")."""
    point = np.asarray(base_ft, dtype=float).copy()
    if axis in ("x", "y", "z"):
        point["xyz".index(axis)] += step_ft
        return point
    radius = float(math.hypot(point[0], point[1]))
    angle = math.atan2(point[1], point[0])
    if axis == "radial":
        radius = max(radius + step_ft, 0.0)
    elif axis == "around the mast":
        angle += step_ft / max(radius, 1e-6)
    else:
        raise ValueError(f"axis {axis!r} is not x, y, z, radial or around the mast")
    point[0], point[1] = radius * math.cos(angle), radius * math.sin(angle)
    return point


def controller_lost(health: ControllerHealth) -> str | None:
    """The banner's words for a controller that is not running, or None when it is."""
    if health.status not in ("lost", "restarting"):
        return None
    return f"{health.last_loss}; it restarts stopped, with the e-stop latched"
