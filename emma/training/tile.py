"""One tile's work, in whichever process a backend runs it: the task, its result, and
`train_tile`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from emma.arm.model import Model
from emma.tables.grid import Grid
from emma.tables.table import Reason
from emma.training.profiles import Profile
from emma.training.trainer import CancelCallback, TrainerSettings, WarmStart, train

# ------------------------------------------------------------------ one tile's work


class Step(NamedTuple):
    """One unit of work: a tile's stage 1 (train it against the halo of earlier waves) or
    stage 2 (co-evolve it again against all its neighbours: the edges both ways)."""

    stage: int
    number: int

    def __str__(self) -> str:
        return f"tile {self.number} (stage {self.stage})"


@dataclass(frozen=True)
class TileTask:
    """What a worker needs to train one tile: its sub-grid (the tile's box and one layer
    round it), which of those nodes are the tile's own and which the halo, the halo's
    configurations, the seed and the schedule."""

    number: int
    grid: Grid
    own: np.ndarray
    halo: np.ndarray
    halo_q10: np.ndarray
    seed: int
    profile: Profile
    settings: TrainerSettings
    region: np.ndarray | None = None

    @property
    def n_nodes(self) -> int:
        return int(self.own.sum())


@dataclass(frozen=True)
class TileResult:
    """A trained tile (arrays over its sub-grid) and what it cost."""

    number: int
    q10: np.ndarray
    reached: np.ndarray
    error_ft: np.ndarray
    reason: np.ndarray
    fk_evaluations: int
    counters: dict[str, int]
    seconds: float
    worker: str = ""


def train_tile(model: Model, task: TileTask, cancel: CancelCallback | None = None) -> TileResult:
    """Train one tile (in whichever process runs it)."""
    import os
    import socket

    started = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    if not task.own.any():
        # Stage 2 of a tile none of whose nodes was reached: nothing to co-evolve.
        return TileResult(
            number=task.number,
            q10=task.halo_q10,
            reached=np.zeros(task.grid.shape, dtype=bool),
            error_ft=np.full(task.grid.shape, np.nan),
            reason=np.full(task.grid.shape, Reason.OUTSIDE_TANK, dtype=np.int8),
            fk_evaluations=0,
            counters={},
            seconds=time.perf_counter() - started,
            worker=worker,
        )
    warm = None
    if task.region is not None:  # stage 2: every node given, the halo fixed
        given = task.own | task.halo
        warm = WarmStart(q10=task.halo_q10, given=given, fixed=task.halo, region=task.region)
    elif task.halo.any():
        warm = WarmStart(q10=task.halo_q10, given=task.halo, fixed=task.halo, grow=True)
    table = train(
        model,
        task.grid.with_inside(task.own | task.halo),
        profile=task.profile,
        settings=task.settings,
        seed=task.seed,
        cancel=cancel,
        warm_start=warm,
    )
    counters = {k: int(v) for k, v in table.meta["counters"].items()}
    return TileResult(
        number=task.number,
        q10=table.q10,
        reached=table.reached,
        error_ft=table.error_ft,
        reason=table.reason,
        fk_evaluations=int(table.meta["fk_evaluations"]),
        counters=counters,
        seconds=time.perf_counter() - started,
        worker=worker,
    )
