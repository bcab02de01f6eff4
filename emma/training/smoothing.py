"""Co-evolution of a training run: the paper's strategies (`emma.training.coevolution`), or
our smoothing with the twin and branch moves across the seams between regions.
"""

from __future__ import annotations

import math

import numpy as np

from emma.arm.symmetry import mirror_preserves_legality
from emma.training.coevolution import STRATEGIES, penalty_rule, smooth_pass, twin_pass
from emma.training.es import es_pass
from emma.training.run import (
    BRANCH_ROUNDS,
    BRANCH_STEP_DEG,
    SEAM_DEG,
    SMOOTH_WINDOW,
    RunState,
    _Stall,
    _steps_over,
)


class Smoother(RunState):
    """The co-evolution phase of a run: the paper's strategies, or our smoothing with the
    twin and branch moves; a node it pushes out of tolerance gets its configuration back."""

    def coevolve(self) -> None:
        """The chosen co-evolution strategy on the reached nodes."""
        s = self.settings
        if s.coevolution == "none" or s.coevolution_passes == 0:
            return
        self.hood.members = self.reached()
        snapshot = self.batch.q.copy()
        phase = f"coevolution:{s.coevolution}"
        if s.coevolution == "smooth":
            self.twins()
            self.seams = self.hood.cut_seams(self.batch, self.region, math.radians(SEAM_DEG))
            self.smooth(phase)
            for _ in range(BRANCH_ROUNDS):
                if self.switch_branches() == 0:
                    break
                self.seams = self.hood.cut_seams(self.batch, self.region, math.radians(SEAM_DEG))
                self.smooth(phase)
        else:
            strategy = "penalty_relaxed" if s.coevolution == "alternating" else s.coevolution
            assert strategy in STRATEGIES
            rule = penalty_rule(self.batch, self.hood, strategy, s.relaxed_distance_ft)
            parameters = s.strategy._replace(converged_ft=-1.0)
            stall = _Stall(s.coevolution_stall_passes)
            for _ in range(s.coevolution_passes):
                counts = np.zeros_like(self.batch.kept)
                for colour in (0, 1):
                    active = self.hood.members & self.hood.movable & (self.hood.colour == colour)
                    es_pass(self.batch, active, parameters, self.rng, accept=rule, kept=counts)
                if s.coevolution == "alternating":
                    self.distance_pass()
                self.report(phase)
                if stall.over(self._mean_penalty(), int(self.reached().sum())):
                    break
        self._restore_lost(snapshot)

    def smooth(self, phase: str) -> None:
        """Smoothing passes (with the twin moves) until the energy stalls."""
        s = self.settings
        fraction = np.full(self.batch.size, 0.5)
        history = [self.hood.total_energy(self.batch)]
        for _ in range(s.coevolution_passes):
            kept = self.twins() + smooth_pass(
                self.batch,
                self.hood,
                fraction,
                damping=s.damping,
                keep_within_ft=0.5 * self.tolerance,
            )
            history.append(self.hood.total_energy(self.batch))
            self.report(phase)
            window = history[-SMOOTH_WINDOW - 1 :]
            if kept == 0 or (
                len(window) > SMOOTH_WINDOW and window[0] - window[-1] < 1e-3 * window[0]
            ):
                break

    def switch_branches(self) -> int:
        """Branch moves across the seams, in checkerboard order: a node next to a node of
        another region (another walk's branch) is carried onto its target from that
        neighbour (continuation); it takes the result, and that region, when this leaves
        fewer of its edges with a joint step over `BRANCH_STEP_DEG`. Returns the moves."""
        goal = math.radians(BRANCH_STEP_DEG)
        switched = 0
        for colour in (0, 1):
            index = self.hood.active(colour)
            nb = np.maximum(self.hood.neighbours[index], 0)
            valid = self.hood.valid(index)
            other = valid & (self.region[nb] != self.region[index, None])
            if not other.any():
                continue
            moved, rows, cols = self.carry(index, other)
            over = _steps_over(self.batch.q, nb[rows], valid[rows], moved.q, goal)
            score = np.where(moved.reached(self.tolerance), over, np.inf)
            now = _steps_over(self.batch.q, nb, valid, self.batch.q[index], goal)
            slot = self.adopt(index, moved, rows, cols, score, now)
            taken = slot >= 0
            self.region[index[taken]] = self.region[nb[taken, slot[taken]]]
            switched += int(taken.sum())
        self.branch_moves += switched
        return switched

    def twins(self) -> int:
        """Offer every member node its exact symmetric twins (`emma.arm.symmetry`)."""
        return twin_pass(
            self.batch,
            self.hood,
            self.mast,
            with_mirror=mirror_preserves_legality(self.model),
            keep_within_ft=0.5 * self.tolerance,
        )

    def distance_pass(self) -> None:
        """One (1+1)-ES distance pass over the members that are not converged."""
        s = self.settings
        converged = self.batch.hard_ok & (self.batch.distance_ft <= s.converged_ft)
        es_pass(self.batch, self.hood.members & ~converged & ~self.fixed, s.strategy, self.rng)

    def _restore_lost(self, snapshot: np.ndarray) -> None:
        """A node co-evolution pushed out of tolerance gets its reached configuration back."""
        lost = np.flatnonzero(self.hood.members & ~self.reached())
        if lost.size:
            result = self.batch.evaluate(snapshot[lost], lost)
            self.batch.commit(lost, snapshot[lost], result, np.ones(lost.size, bool))
            self.reverted += int(lost.size)
