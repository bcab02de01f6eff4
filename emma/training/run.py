"""The state of one training run, which every phase works on: its nodes and their batch,
the neighbourhood, the reasons, the warm start's fixed nodes; its reports and polish.
"""

from __future__ import annotations

import math
import time

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import N_POSITIONING
from emma.errors import CancelledError
from emma.tables.grid import Grid
from emma.tables.table import Reason
from emma.training.coevolution import Neighbourhood
from emma.training.es import Batch, continuation, polish
from emma.training.profiles import Profile
from emma.training.settings import (
    CancelCallback,
    ProgressCallback,
    TrainerSettings,
    TrainingProgress,
    WarmStart,
)


class _Stall:
    """Whether `passes` passes in a row neither lowered a penalty by 0.1 % nor reached
    another node (never, with passes 0)."""

    def __init__(self, passes: int) -> None:
        self.passes = passes
        self.best = (math.inf, -1)
        self.since = 0

    def over(self, penalty: float, reached: int) -> bool:
        best_penalty, best_reached = self.best
        if penalty < best_penalty * (1.0 - 1e-3) or reached > best_reached:
            self.best = (min(penalty, best_penalty), max(reached, best_reached))
            self.since = 0
        else:
            self.since += 1
        return self.passes > 0 and self.since >= self.passes


ANCHOR_STARTS = 16
ANCHOR_CANDIDATES = 9
ANCHOR_PASSES = 3
MAX_WALKS = 5
CONTINUATION_STEPS = 4
BRANCH_ROUNDS = 4
BRANCH_STEP_DEG = 10.0  # the joint step the branch moves count edges over
SEAM_DEG = 30.0  # a joint step this large after the twin moves: different branches
SMOOTH_WINDOW = 5  # passes over which smoothing must still lower the energy by 0.1 %
POSTURE_GAIN = 0.2


def _steps_over(
    q: np.ndarray, neighbours: np.ndarray, valid: np.ndarray, at: np.ndarray, bound_rad: float
) -> np.ndarray:
    """How many neighbours `(n, K)` (where `valid`) configurations `at` `(n, 10)` differ
    from by more than `bound_rad` in some joint, mast excluded: `(n,)` (float)."""
    step = np.abs(q[neighbours] - at[:, None, :])[..., 1:].max(axis=-1)
    return ((step > bound_rad) & valid).sum(axis=1).astype(np.float64)


class RunState:
    """The state of one training run (the only stateful part of training), its reports and
    its polish, and the continuation onto nodes from their neighbours: what every phase
    works on."""

    def __init__(
        self,
        model: Model,
        grid: Grid,
        profile: Profile,
        settings: TrainerSettings,
        seed: int,
        progress: ProgressCallback | None,
        cancel: CancelCallback | None,
        warm: WarmStart | None = None,
    ) -> None:
        self.model, self.grid, self.profile, self.settings = model, grid, profile, settings
        self.warm = warm
        self.seed = seed
        self.progress, self.cancel = progress, cancel
        self.rng = np.random.default_rng(seed)
        self.started = time.perf_counter()
        self.pass_number = 0
        self.tolerance = settings.tolerance_ft

        self.nodes = np.flatnonzero(grid.inside.reshape(-1))
        targets = grid.nodes.reshape(-1, 3)[self.nodes]
        self.free = np.ones(N_POSITIONING, dtype=bool)
        if grid.kind == "plane":
            self.free[0] = False
            self.mast = np.zeros(len(self.nodes))
        else:
            self.mast = np.arctan2(targets[:, 1], targets[:, 0])
        position = np.full(grid.size, -1, dtype=np.int64)
        position[self.nodes] = np.arange(len(self.nodes))
        table = grid.neighbour_table[self.nodes]
        neighbours = np.where(table >= 0, position[np.maximum(table, 0)], -1)
        q0 = np.zeros((len(self.nodes), N_POSITIONING))
        q0[:, 0] = self.mast
        self.batch = Batch(model, profile, targets, self.free, q0)
        self.hood = Neighbourhood(
            neighbours,
            grid.colour.reshape(-1)[self.nodes],
            np.zeros(len(self.nodes), bool),
            step_bound_rad=math.radians(settings.step_bound_deg),
            excess_weight=settings.step_excess_weight,
            plane_weight=settings.plane_weight,
        )
        self.reason = np.full(len(self.nodes), Reason.OUT_OF_REACH, dtype=np.int8)
        self.proven = np.zeros(len(self.nodes), dtype=bool)
        self.extra_evaluations = 0
        self.reverted = 0
        self.seams = 0
        self.branch_moves = 0
        self.region = np.full(len(self.nodes), -1, dtype=np.int64)
        self.fixed = np.zeros(len(self.nodes), dtype=bool)
        self.fixed_q = np.zeros((0, N_POSITIONING))
        if warm is not None:
            self.fixed = warm.fixed.reshape(-1)[self.nodes] & warm.given.reshape(-1)[self.nodes]
            self.fixed_q = warm.q10.reshape(-1, N_POSITIONING)[self.nodes][self.fixed].copy()
        self.hood.movable = ~self.fixed

    # ------------------------------------------------------------------ reporting

    def reached(self) -> np.ndarray:
        return self.batch.reached(self.tolerance)

    def fk_evaluations(self) -> int:
        c = self.batch.counters
        return c.fk_evaluations + c.jacobian_evaluations + self.extra_evaluations

    def report(self, phase: str) -> None:
        """Count a pass, tell the caller where we are, and honour a cancel request."""
        self._hold_fixed()
        self.pass_number += 1
        if self.progress is not None:
            reached = self.reached()
            distance = self.batch.distance_ft
            finite = distance[np.isfinite(distance)]
            mean_step, step = self._steps(reached)
            self.progress(
                TrainingProgress(
                    pass_number=self.pass_number,
                    phase=phase,
                    nodes_reached=int(reached.sum()),
                    nodes_total=len(self.nodes),
                    best_distance_ft=float(finite.min()) if finite.size else math.inf,
                    mean_distance_ft=float(finite.mean()) if finite.size else math.inf,
                    penalty_mean_rad=self._mean_penalty(),
                    max_step_deg=step,
                    fk_evaluations=self.fk_evaluations(),
                    elapsed_s=time.perf_counter() - self.started,
                    mean_step_deg=mean_step,
                )
            )
        if self.cancel is not None and self.cancel():
            raise CancelledError(
                f"training cancelled during {phase} after {self.pass_number} passes"
            )

    def _hold_fixed(self) -> None:
        """Put the fixed nodes of a warm start back where they were (after every pass:
        they are the boundary the other nodes are trained against, never trained)."""
        index = np.flatnonzero(self.fixed)
        if index.size == 0:
            return
        moved = np.flatnonzero((self.batch.q[index] != self.fixed_q).any(axis=1))
        if moved.size:
            result = self.batch.evaluate(self.fixed_q[moved], index[moved])
            self.batch.commit(index[moved], self.fixed_q[moved], result, np.ones(moved.size, bool))

    def _steps(self, members: np.ndarray) -> tuple[float, float]:
        """Mean and largest (deg) of each member's largest joint step to a member
        neighbour (mast excluded), as `Table.stats` counts them."""
        nb = self.hood.neighbours
        valid = (nb >= 0) & members[:, None] & members[np.maximum(nb, 0)]
        if not valid.any():
            return 0.0, 0.0
        d = np.abs(self.batch.q[np.maximum(nb, 0)] - self.batch.q[:, None, :])[..., 1:].max(-1)
        per_node = np.degrees(np.where(valid, d, 0.0).max(axis=1))[members]
        return float(per_node.mean()), float(per_node.max())

    # ------------------------------------------------------------------ phases

    def polish(
        self,
        index: np.ndarray,
        batch: Batch | None = None,
        *,
        posture: bool = True,
        off_stops: bool = True,
    ) -> None:
        """The damped-least-squares polish (when on). In the null space, `posture` pulls
        towards mid-range (for anchors: not when growing from a neighbour, which should be
        followed) and `off_stops` pushes off the joint stops (not after co-evolution, which
        it would undo: then only the TCP is polished)."""
        if self.settings.polish and index.size:
            polish(
                batch or self.batch,
                index,
                self.settings.polish_iterations,
                self.settings.damping,
                stop_margin_rad=self._margin_rad() if off_stops else 0.0,
                posture_gain=POSTURE_GAIN if posture else 0.0,
            )

    def _margin_rad(self) -> float:
        if self.profile.stop_margin == "off":
            return 0.0
        return math.radians(self.profile.stop_margin_deg)

    def _mean_penalty(self) -> float:
        reached = self.reached()
        members = Neighbourhood(self.hood.neighbours, self.hood.colour, reached)
        penalty = members.all_penalties(self.batch)[reached]
        return float(penalty.mean()) if penalty.size else 0.0

    def carry(self, index: np.ndarray, sources: np.ndarray) -> tuple[Batch, np.ndarray, np.ndarray]:
        """Continuation onto nodes `index` `(n,)` from their neighbours where `sources`
        `(n, K)`: the results (a batch, one per source) and their (row, slot) in `sources`."""
        rows, cols = np.nonzero(sources)
        origin = self.hood.neighbours[index[rows], cols]
        s = self.settings
        moved = continuation(
            self.batch,
            index[rows],
            self.batch.q[origin],
            self.batch.targets[origin],
            CONTINUATION_STEPS,
            s.polish_iterations,
            s.damping,
            stop_margin_rad=self._margin_rad(),
        )
        return moved, rows, cols

    def adopt(
        self,
        index: np.ndarray,
        moved: Batch,
        rows: np.ndarray,
        cols: np.ndarray,
        score: np.ndarray,
        current: np.ndarray,
    ) -> np.ndarray:
        """Each node `index[i]` takes its lowest-`score` result of `carry` (rows, cols),
        when that is below `current[i]` (inf: not at all). Returns the slots taken `(n,)`
        (-1 where a node kept its configuration)."""
        table = np.full((index.size, self.hood.neighbours.shape[1]), np.inf)
        table[rows, cols] = score
        lookup = np.full(table.shape, -1)
        lookup[rows, cols] = np.arange(rows.size)
        best = np.argmin(table, axis=1)
        take = table[np.arange(index.size), best] < current
        chosen = lookup[np.flatnonzero(take), best[take]]
        taken = index[take]
        if taken.size:
            result = self.batch.evaluate(moved.q[chosen], taken)
            self.batch.commit(taken, moved.q[chosen], result, np.ones(taken.size, dtype=bool))
            self.batch.kept[taken] = 0
        return np.where(take, best, -1)
