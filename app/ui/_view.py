"""What the UI shows, as plain data: built once per refresh, read by every browser's panel.

`StationView` holds no viser objects and no robot logic; it is the controller state (and
the station's table and jobs) put in the operator's units and words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

if TYPE_CHECKING:
    from app.worlds import WorldChange

Mode = Literal["robotic", "teleop", "stopped"]
MODES: tuple[Mode, ...] = ("robotic", "teleop", "stopped")


ACTIVE_JOB_STATUSES: tuple[str, ...] = ("queued", "running")
RECENT_FINISHED_JOBS = 3
"""The training panel also lists this many of the newest finished jobs, with their outcome."""


@dataclass(frozen=True)
class JobView:
    """One training job as the panel lists it: id, table name, status, progress, and
    whether a cancel can still be asked for (queued or running, not asked yet)."""

    id: str
    name: str
    status: str
    fraction: float
    text: str
    cancellable: bool = False

    @property
    def active(self) -> bool:
        return self.status in ACTIVE_JOB_STATUSES


@dataclass(frozen=True)
class StationView:
    """One snapshot of what the UI draws and writes (degrees and feet).

    q_rad: measured angles (20,), for the scene. q11_deg: the value each joint slider
    shows (the joint targets in teleop, the measured joints otherwise).
    """

    mode: Mode
    q_rad: np.ndarray
    q11_deg: np.ndarray
    tcp_ft: np.ndarray
    target_ft: np.ndarray | None
    tcp_to_target_ft: float | None
    ik_error_ft: float | None
    speed_scale: float
    estopped: bool
    stopped_by: tuple[str, ...]
    limits: tuple[str, ...]
    fault: str | None
    holder: str | None
    table_name: str
    table_names: tuple[str, ...] = ()
    jobs: tuple[JobView, ...] = field(default_factory=tuple)
    asking: tuple[str, ...] = ()
    """Operator ids of the browsers that ask the holder for control, oldest first."""
    controller_lost: str | None = None
    """Why the controller process is not running (lost, restarting), or None."""
    pending_text: str | None = None
    """What the command that waits for Go would do, or None."""
    pending_owner: str | None = None
    """The browser whose command waits for Go."""
    resync_sliders: bool = False
    """A joint move waits for Go or was just cancelled: the sliders show the targets."""
    tank_clearance_ft: float = math.inf
    """The measured arm's clearance from the tank and its contents (feet)."""
    edge_note: str | None = None
    """The target lies beyond the table's reached cells, where the IK extrapolates: how
    far, in words; None inside them or with no target."""
    drive: str | None = None
    """The drives in words (link, round trip, faults), or None on sim while all is well."""

    @property
    def arm_status(self) -> Literal["ok", "limited", "stopped"]:
        """How the arm is painted: stopped (e-stop, watchdog, fault, controller lost),
        limited, or ok."""
        if (
            self.estopped
            or self.stopped_by
            or self.fault
            or self.controller_lost
            or self.mode == "stopped"
        ):
            return "stopped"
        if any(is_warning_limit(text) for text in self.limits):
            return "limited"
        if self.tank_clearance_ft < NEAR_FT:
            return "limited"  # amber: near the tank or something in it
        return "ok"


NEAR_FT = 1.0
"""The arm is painted amber when its clearance from the tank or its contents is below this."""

NOMINAL_LIMITS: tuple[str, ...] = ("TCP speed limit",)
"""Limits that shape every normal move (the TCP speed cap): not a warning."""


def is_warning_limit(text: str) -> bool:
    """Whether an active limit (a sentence of the controller) should turn the arm yellow."""
    return not any(nominal in text for nominal in NOMINAL_LIMITS)


def job_view(
    record_id: str,
    name: str,
    status: str,
    progress: dict | None,
    *,
    cancel_requested: bool = False,
    error: str | None = None,
) -> JobView:
    """A job's status and progress in words and as a fraction 0..1, from its record (the
    progress dict is the trainer's `TrainingProgress` as data: phase, pass_number,
    nodes_reached of nodes_total). The bar shows the share of nodes reached so far.

    A running job whose cancel was asked for reads "cancelling" until the runner records
    it cancelled; a finished one says how it ended (with the error of a failed one).
    """
    progress = progress or {}
    reached = progress.get("nodes_reached")
    total = progress.get("nodes_total")
    fraction = 0.0
    if isinstance(reached, int | float) and isinstance(total, int | float) and total > 0:
        fraction = float(np.clip(float(reached) / float(total), 0.0, 1.0))
    active = status in ACTIVE_JOB_STATUSES
    cancelling = active and cancel_requested
    words = ["cancelling" if cancelling else status]
    if error and status in ("failed", "interrupted"):
        words[0] = f"{status} ({error})"
    if "phase" in progress and active:
        words.append(f"{progress['phase']} (pass {progress.get('pass_number', '?')})")
    if reached is not None and total is not None:
        words.append(f"{reached} of {total} nodes reached")
    return JobView(
        id=record_id,
        name=name,
        status=status,
        fraction=fraction,
        text=", ".join(words),
        cancellable=active and not cancel_requested,
    )


def panel_jobs(jobs: list[JobView]) -> tuple[JobView, ...]:
    """The jobs the training panel lists, from the newest first: every queued or running
    one, then the `RECENT_FINISHED_JOBS` newest finished ones (so a cancel shows its end)."""
    active = [job for job in jobs if job.active]
    finished = [job for job in jobs if not job.active][:RECENT_FINISHED_JOBS]
    return (*active, *finished)


def format_point(point_ft: np.ndarray | None) -> str:
    """`(x, y, z)` in feet with two decimals, or a dash."""
    if point_ft is None:
        return "–"
    x, y, z = (float(v) for v in point_ft)
    return f"({x:.2f}, {y:.2f}, {z:.2f}) ft"


def format_length(length_ft: float | None) -> str:
    """A length in feet and inches (errors are small: inches read better), or a dash."""
    if length_ft is None or not np.isfinite(length_ft):
        return "–"
    return f"{length_ft:.3f} ft ({12.0 * length_ft:.2f} in)"


def world_change_text(change: WorldChange, name: str) -> str:
    """What an edit of the world did, for the engineer who made it."""
    present = name in {o.name for o in change.world.objects}
    what = ("added" if change.created else "changed") if present else "removed"
    text = f"{name} {what}: world revision {change.world.revision}."
    impact = change.impact
    if impact is not None and impact.reached:
        text += (
            f" {impact.invalidated} of the active table's {impact.reached} reached nodes are "
            f"invalidated ({impact.invalidated / impact.reached:.1%})."
        )
    if change.table_fits:
        return text + " The active table was trained in this world: it serves again."
    return text + (
        " The active table was trained for another world: robotic mode is refused until a "
        "table for this one is active (Training: Retrain the active table, then activate it)."
    )
