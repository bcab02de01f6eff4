"""What the UI shows, as plain data: built once per refresh, read by every browser's panel.

`StationView` holds no viser objects and no robot logic; it is the controller state (and
the station's table and jobs) put in the operator's units and words.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Mode = Literal["robotic", "teleop", "stopped"]
MODES: tuple[Mode, ...] = ("robotic", "teleop", "stopped")


@dataclass(frozen=True)
class JobView:
    """One queued or running training job: its id, table name, status and progress."""

    id: str
    name: str
    status: str
    fraction: float
    text: str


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

    @property
    def arm_status(self) -> Literal["ok", "limited", "stopped"]:
        """How the arm is painted: stopped (e-stop, watchdog, fault), limited, or ok."""
        if self.estopped or self.stopped_by or self.fault:
            return "stopped"
        if any(is_warning_limit(text) for text in self.limits):
            return "limited"
        return "ok"


NOMINAL_LIMITS: tuple[str, ...] = ("TCP speed limit",)
"""Limits that shape every normal move (the TCP speed cap): not a warning."""


def is_warning_limit(text: str) -> bool:
    """Whether an active limit (a sentence of the controller) should turn the arm yellow."""
    return not any(nominal in text for nominal in NOMINAL_LIMITS)


def job_view(record_id: str, name: str, status: str, progress: dict | None) -> JobView:
    """A job's progress in words and as a fraction 0..1, from its record's progress dict
    (the trainer's `TrainingProgress` as data: phase, pass_number, nodes_reached of
    nodes_total). The bar shows the share of nodes reached so far."""
    progress = progress or {}
    reached = progress.get("nodes_reached")
    total = progress.get("nodes_total")
    fraction = 0.0
    if isinstance(reached, int | float) and isinstance(total, int | float) and total > 0:
        fraction = float(np.clip(float(reached) / float(total), 0.0, 1.0))
    words = [status]
    if "phase" in progress:
        words.append(f"{progress['phase']} (pass {progress.get('pass_number', '?')})")
    if reached is not None and total is not None:
        words.append(f"{reached} of {total} nodes reached")
    return JobView(id=record_id, name=name, status=status, fraction=fraction, text=", ".join(words))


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
