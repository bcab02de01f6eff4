"""Seeding a training run: a warm start, walk seeding (an anchor solved near the middle of
the grid and grown through it by continuation, then anchors spread over what is left),
and the seeds neighbours offer.
"""

from __future__ import annotations

import numpy as np

from emma.arm.kinematics import wrap_angle
from emma.arm.spec import N_POSITIONING
from emma.training.coevolution import Neighbourhood
from emma.training.es import Batch, adopt_best, es_pass, random_configurations
from emma.training.run import ANCHOR_CANDIDATES, ANCHOR_PASSES, ANCHOR_STARTS, MAX_WALKS, RunState


class Seeder(RunState):
    """The seeding phases of a run: a warm start, walk seeding (anchors solved from many
    random starts, grown through the grid by continuation) and seeds that neighbours
    offer."""

    def warm_start(self) -> None:
        """Start every node that has one from its given configuration; the others take
        their reached neighbours' in the solve passes."""
        assert self.warm is not None
        given = np.flatnonzero(self.warm.given.reshape(-1)[self.nodes])
        q = self.warm.q10.reshape(-1, N_POSITIONING)[self.nodes][given]
        result = self.batch.evaluate(q, given)
        self.batch.commit(given, q, result, np.ones(given.size, bool))
        if self.warm.region is None:
            self.region[:] = 0  # one region: the old table's branch
        else:
            self.region[:] = self.warm.region.reshape(-1)[self.nodes]
        self.report("seed")

    def seed_from_neighbours(self, index: np.ndarray) -> np.ndarray:
        """Offer nodes `index` their reached neighbours' solutions; returns the takers."""
        reached = self.reached()
        nb = self.hood.neighbours[index]
        valid = (nb >= 0) & reached[np.maximum(nb, 0)]
        before = self.batch.q[index].copy()
        adopt_best(self.batch, index, self.carried_round(index, np.maximum(nb, 0)), valid)
        return index[(self.batch.q[index] != before).any(axis=1)]

    def carried_round(self, index: np.ndarray, sources: np.ndarray) -> np.ndarray:
        """The configurations of nodes `sources` `(n, K)` carried round the tank axis to the
        azimuths of nodes `index` `(n,)`: the mast turned by the azimuth between them (and
        wrapped into its -180..180 deg), the other joints unchanged. On a plane table (mast
        0) they are the sources' own. `(n, K, 10)` rad."""
        q = self.batch.q[sources].copy()
        if self.grid.kind != "plane":
            turn = self.mast[index][:, None] - self.mast[sources]
            q[..., 0] = wrap_angle(q[..., 0] + wrap_angle(turn))
        return q

    def solve_anchors(self, candidates: np.ndarray) -> int:
        """Solve candidate nodes from many random starts at once (ES and polish); commit
        each one reached. Returns how many were."""
        copies = np.repeat(candidates, ANCHOR_STARTS)
        trial = Batch(
            self.model,
            self.profile,
            self.batch.targets[copies],
            self.free,
            np.zeros((copies.size, N_POSITIONING)),
            counters=self.batch.counters,
        )
        everyone = np.arange(copies.size)
        random_configurations(
            trial, everyone, self.rng, self.settings.random_tries, self.mast[copies]
        )
        for _ in range(ANCHOR_PASSES):
            es_pass(trial, np.ones(copies.size, bool), self.settings.strategy, self.rng)
            self.polish(everyone, trial)
        score = np.where(trial.reached(self.tolerance), trial.fitness, np.inf)
        score = score.reshape(candidates.size, ANCHOR_STARTS)
        best = np.argmin(score, axis=1)
        solved = np.isfinite(score[np.arange(candidates.size), best])
        rows = (np.arange(candidates.size) * ANCHOR_STARTS + best)[solved]
        index = candidates[solved]
        result = self.batch.evaluate(trial.q[rows], index)
        self.batch.commit(index, trial.q[rows], result, np.ones(index.size, bool))
        return int(solved.sum())

    def spread(self, pending: np.ndarray, count: int) -> np.ndarray:
        """Up to `count` of the `pending` nodes spread over the grid (farthest-point
        sampling from the one nearest their middle)."""
        if pending.size <= count:
            return pending
        points = self.batch.targets[pending]
        chosen = [int(np.argmin(np.linalg.norm(points - np.median(points, axis=0), axis=1)))]
        gap = np.linalg.norm(points - points[chosen[0]], axis=1)
        while len(chosen) < count:
            chosen.append(int(np.argmax(gap)))
            gap = np.minimum(gap, np.linalg.norm(points - points[chosen[-1]], axis=1))
        return pending[np.array(chosen)]

    def grow(self) -> None:
        """Grow the solved regions into their unreached neighbours, one layer at a time
        (continuation: each node starts from its best reached neighbour and is polished
        onto its target without a posture pull, so it stays on that neighbour's branch;
        a node the polish misses is carried from each reached neighbour in short moves)."""
        fresh = self.reached()
        while fresh.any():
            before = self.reached()
            nb = self.hood.neighbours
            near_fresh = ((nb >= 0) & fresh[np.maximum(nb, 0)]).any(axis=1)
            front = np.flatnonzero(~before & near_fresh)
            self.polish(self.seed_from_neighbours(front), posture=False)
            missed = front[~self.reached()[front]]
            if missed.size and self.settings.polish:
                self.carry_from_neighbours(missed)
            fresh = self.reached() & ~before

    def carry_from_neighbours(self, index: np.ndarray) -> None:
        """Continuation onto nodes `index` from every reached neighbour of each; a node
        takes, of the results that reach it, the one closest to its reached neighbours."""
        reached = self.reached()
        nb = self.hood.neighbours[index]
        moved, rows, cols = self.carry(index, (nb >= 0) & reached[np.maximum(nb, 0)])
        members = Neighbourhood(self.hood.neighbours, self.hood.colour, reached)
        closeness = members.energy(self.batch, index[rows], moved.q)
        score = np.where(moved.reached(self.tolerance), closeness, np.inf)
        self.adopt(index, moved, rows, cols, score, np.full(index.size, np.inf))

    def walk(self, *, from_given: bool = False) -> None:
        """Walk seeding: solve one anchor near the middle of the grid and grow its region
        through the grid (one branch of solutions for all it reaches); then anchors spread
        over the nodes still unreached, grown together. from_given: the first region is
        grown from the nodes a warm start gave instead (region 0), then the anchors."""
        tried = np.zeros(self.batch.size, dtype=bool)
        first = 0
        if from_given:
            self.region[:] = -1
            self.grow()
            self.region[self.reached()] = 0
            first = 1
            self.report("seed")
        else:
            self.batch.forget(np.arange(self.batch.size))
        for walk in range(first, MAX_WALKS):
            pending = np.flatnonzero(~self.reached() & ~tried)
            if pending.size == 0:
                break
            candidates = self.spread(pending, 1 if walk == 0 else ANCHOR_CANDIDATES)
            tried[candidates] = True
            if self.solve_anchors(candidates):
                self.grow()
            self.region[(self.region < 0) & self.reached()] = walk
            self.report("seed")
        unseeded = np.flatnonzero(~np.isfinite(self.batch.fitness))
        if unseeded.size:
            random_configurations(
                self.batch, unseeded, self.rng, self.settings.random_tries, self.mast
            )

    def _levels(self, sources: np.ndarray, allowed: np.ndarray) -> np.ndarray:
        """Breadth-first distance of every node from `sources` over the neighbour graph,
        stepping only on `allowed` nodes (-1 where not reached)."""
        level = np.full(self.batch.size, -1, dtype=np.int64)
        level[sources] = 0
        frontier = sources
        depth = 0
        while frontier.size:
            depth += 1
            nb = self.hood.neighbours[frontier].reshape(-1)
            nb = np.unique(nb[nb >= 0])
            frontier = nb[(level[nb] < 0) & allowed[nb]]
            level[frontier] = depth
        return level
