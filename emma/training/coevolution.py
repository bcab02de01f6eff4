"""Co-evolution: making neighbouring nodes' configurations close (SPEC section 6).

The penalty of a node is the sum of the joint-space distances between its configuration
and those of its grid neighbours (4 in a plane, 6 in a volume); only member nodes (those
in the table: reached) count. Nodes are updated in checkerboard order, so no two
neighbours move at once and every node's penalty is measured against fixed neighbours.

The paper's strategies, as rules for keeping a mutation of the (1+1)-ES:

- ``penalty_strict``: the penalty drops and the distance does not worsen (the paper found
  this fails: the distance rule freezes the nodes);
- ``penalty_relaxed``: the penalty drops and the node stays within `relaxed_distance_ft`
  of its target (or no farther than it was);
- ``both``: the penalty and the fitness both improve, with resets and give-ups;
- ``alternating`` (the trainer's schedule): relaxed-penalty passes and distance passes in
  turn — the strategy the paper found to work.

Our addition, ``smooth``: each node moves towards the mean of its neighbours in the null
space of its TCP Jacobian, with a damped-least-squares correction that keeps the TCP on
the node; a move is kept when it lowers the node's smoothing energy (`Neighbourhood`: the
squared joint steps to its neighbours, steps beyond a bound weighed more, the out-of-plane
joints pulled towards 0; edges across a seam left out). Before and between smoothing
passes, `twin_pass` offers every node its exact symmetric twins (`emma.arm.symmetry`: the
wrist flip, the mirror in the node's plane), which no small move can reach, and keeps the
one closest to its neighbours.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from emma.arm.symmetry import PLANE_JOINTS, twins
from emma.training.es import Accept, Batch, dls_step
from emma.training.profiles import Evaluation

Strategy = Literal["penalty_strict", "penalty_relaxed", "both"]
STRATEGIES: tuple[Strategy, ...] = ("penalty_strict", "penalty_relaxed", "both")

MIN_STEP_FRACTION = 1.0 / 64.0
MAX_STEP_FRACTION = 1.9  # over-relaxation: faster than plain Gauss-Seidel, still stable


class Neighbourhood:
    """Neighbours of the batch's nodes and which nodes are members.

    neighbours: `(N, K)` batch indices, -1 where there is none. colour: `(N,)` 0/1.
    members: `(N,)` bool, the nodes whose configurations count; `movable` (all, unless
    set) the members the passes may move (the others are a fixed boundary, e.g. a tile's
    halo or the ring round a retrained region). step_bound_rad and
    excess_weight shape the smoothing's energy: a joint difference to a neighbour beyond
    the bound costs `excess_weight` times its excess squared on top of its square, so the
    smoothing works hardest on the largest steps (0: the plain sum of squares).
    plane_weight: each node's out-of-plane joints (`emma.arm.symmetry.PLANE_JOINTS`: the yaws
    and the wrist roll) cost this much times their square, so the arm stays in its plane
    where nothing needs it out of it, and the roll, free where the wrist is straight,
    does not wander.
    """

    def __init__(
        self,
        neighbours: np.ndarray,
        colour: np.ndarray,
        members: np.ndarray,
        *,
        step_bound_rad: float = np.inf,
        excess_weight: float = 0.0,
        plane_weight: float = 0.0,
    ) -> None:
        self.neighbours = neighbours
        self.colour = colour
        self.members = members.copy()
        self.movable: np.ndarray = np.ones(members.shape, dtype=bool)
        self.step_bound_rad = step_bound_rad
        self.excess_weight = excess_weight
        self.plane_weight = plane_weight
        self.linked = np.ones(neighbours.shape, dtype=bool)

    def active(self, colour: int) -> np.ndarray:
        """The movable members of one checkerboard colour (indices)."""
        return np.flatnonzero(self.members & self.movable & (self.colour == colour))

    def valid(self, index: np.ndarray) -> np.ndarray:
        """`(n, K)` bool: neighbour slot k of node index[i] is a member."""
        nb = self.neighbours[index]
        return (nb >= 0) & self.members[np.maximum(nb, 0)]

    def coupled(self, index: np.ndarray) -> np.ndarray:
        """`(n, K)` bool: the member neighbours that the smoothing energy counts (not across
        a seam, see `cut_seams`)."""
        return self.valid(index) & self.linked[index]

    def cut_seams(self, batch: Batch, region: np.ndarray, seam_rad: float) -> int:
        """Stop coupling neighbours of different regions (`region` `(N,)`: the walk that
        seeded each node, -1 for none) whose configurations differ by more than `seam_rad`
        in some joint: they lie on different branches of solutions, and pulling them
        together would only bend their regions. Returns the edges cut (each once)."""
        index = np.arange(batch.size)
        d = np.abs(self.differences(batch, index, batch.q)).max(axis=-1)
        other = region[np.maximum(self.neighbours, 0)]
        apart = (other != region[:, None]) | (region[:, None] < 0)
        seam = self.valid(index) & apart & (d > seam_rad)
        self.linked = ~seam
        return int(seam.sum()) // 2

    def differences(self, batch: Batch, index: np.ndarray, q: np.ndarray) -> np.ndarray:
        """q of the neighbours minus `q` `(n, 10)`: `(n, K, 10)` (rad); the mast's the
        shorter way round (its -180 and 180 deg are one pose; 0 on plane tables)."""
        d = batch.q[np.maximum(self.neighbours[index], 0)] - q[:, None, :]
        d[..., 0] = (d[..., 0] + np.pi) % (2.0 * np.pi) - np.pi
        return d

    def penalty(self, batch: Batch, index: np.ndarray, q: np.ndarray) -> np.ndarray:
        """SPEC penalty `(n,)`: sum of joint-space distances (rad) from `q` to the members
        among the neighbours of nodes `index`."""
        d = np.linalg.norm(self.differences(batch, index, q), axis=-1)
        return np.where(self.valid(index), d, 0.0).sum(axis=1)

    def _excess(self, d: np.ndarray) -> np.ndarray:
        return np.maximum(np.abs(d) - self.step_bound_rad, 0.0)

    def energy(self, batch: Batch, index: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Smoothing energy `(n,)` (rad²) of `q` at nodes `index`: squared joint
        differences to the member neighbours, plus the weighted squared excess."""
        d = self.differences(batch, index, q)
        cost = d * d
        if self.excess_weight > 0.0:
            cost = cost + self.excess_weight * self._excess(d) ** 2
        energy = np.where(self.coupled(index), cost.sum(axis=-1), 0.0).sum(axis=1)
        if self.plane_weight > 0.0:
            energy = energy + self.plane_weight * (q[:, PLANE_JOINTS] ** 2).sum(axis=-1)
        return energy

    def pull(self, batch: Batch, index: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """Where the energy pulls nodes `index` `(n, 10)` (rad): the offset to the weighted
        mean of their member neighbours, each joint difference weighted by the energy's
        curvature there (1, plus `excess_weight` times the excess fraction beyond the
        bound), as in iteratively reweighted least squares; for the plain energy, the
        offset to the mean; the plane term pulls the out-of-plane joints towards 0. valid:
        `(n, K)` their member neighbours (at least one each)."""
        q = batch.q[index]
        d = self.differences(batch, index, q)
        weight = np.broadcast_to(valid[..., None], d.shape).astype(np.float64)
        if self.excess_weight > 0.0:
            fraction = self._excess(d) / np.maximum(np.abs(d), 1e-12)
            weight = weight * (1.0 + self.excess_weight * fraction)
        pulled = (weight * d).sum(axis=1)
        total = weight.sum(axis=1)
        if self.plane_weight > 0.0:
            # The plane term is one more "neighbour" at 0 for the out-of-plane joints.
            pulled[:, PLANE_JOINTS] -= self.plane_weight * q[:, PLANE_JOINTS]
            total[:, PLANE_JOINTS] += self.plane_weight
        return pulled / total

    def total_energy(self, batch: Batch) -> float:
        """Sum of `energy` over the members (rad²)."""
        index = np.flatnonzero(self.members)
        return float(self.energy(batch, index, batch.q[index]).sum())

    def all_penalties(self, batch: Batch) -> np.ndarray:
        """The penalty of every member node `(N,)` (0 for the others)."""
        index = np.arange(batch.size)
        return np.where(self.members, self.penalty(batch, index, batch.q), 0.0)


def penalty_rule(
    batch: Batch, hood: Neighbourhood, strategy: Strategy, relaxed_distance_ft: float
) -> Accept:
    """The keep-rule of a paper strategy (see the module's docstring)."""

    def accept(index: np.ndarray, trial: np.ndarray, result: Evaluation) -> np.ndarray:
        lower_penalty = hood.penalty(batch, index, trial) < hood.penalty(
            batch, index, batch.q[index]
        )
        if strategy == "penalty_strict":
            return lower_penalty & (result.fitness <= batch.fitness[index])
        if strategy == "both":
            return lower_penalty & (result.fitness < batch.fitness[index])
        bound = np.maximum(batch.distance_ft[index], relaxed_distance_ft)
        return lower_penalty & result.hard_ok & (result.distance_ft <= bound)

    return accept


def smooth_pass(
    batch: Batch,
    hood: Neighbourhood,
    step_fraction: np.ndarray,
    *,
    damping: float,
    keep_within_ft: float,
) -> int:
    """One checkerboard pass of our smoothing; returns the number of moves kept.

    step_fraction: `(N,)` how far towards the neighbour mean each node tries to go; grown
    after a kept move, halved after a refused one (updated in place).
    """
    kept_total = 0
    for colour in (0, 1):
        index = hood.active(colour)
        if index.size == 0:
            continue
        valid = hood.coupled(index)
        index, valid = index[valid.any(axis=1)], valid[valid.any(axis=1)]
        if index.size == 0:
            continue
        q = batch.q[index]
        bias = step_fraction[index, None] * hood.pull(batch, index, valid)
        trial = batch.clip(q + dls_step(batch, index, damping, bias, clearance=True))
        result = batch.evaluate(trial, index)
        # Members keep the hard constraints, so their fitness is distance + soft cost.
        soft = batch.fitness[index] - batch.distance_ft[index]
        before = hood.energy(batch, index, q) + soft
        after = hood.energy(batch, index, trial) + result.soft_ft
        # A node the polish left farther than the allowance may stay as far, not farther.
        within = result.distance_ft <= np.maximum(keep_within_ft, batch.distance_ft[index])
        keep = result.hard_ok & within & (after < before)
        batch.commit(index, trial, result, keep)
        step_fraction[index] = np.where(
            keep,
            np.minimum(step_fraction[index] * 1.5, MAX_STEP_FRACTION),
            np.maximum(step_fraction[index] * 0.5, MIN_STEP_FRACTION),
        )
        kept_total += int(keep.sum())
    return kept_total


def twin_pass(
    batch: Batch,
    hood: Neighbourhood,
    plane_rad: np.ndarray,
    *,
    with_mirror: bool,
    keep_within_ft: float,
) -> int:
    """One checkerboard pass of the symmetry moves; returns the number of nodes that moved.

    Each member node with member neighbours takes, of itself and its twins
    (`emma.arm.symmetry.twins`), the one with the lowest squared neighbour distances plus soft
    cost, among those that keep the hard constraints and stay within `keep_within_ft` of
    the target (or no farther than the node is). plane_rad: `(N,)` the azimuth of each
    node's plane (rad); with_mirror: offer the mirror twins (only when it keeps legality).
    """
    moved = 0
    for colour in (0, 1):
        index = hood.active(colour)
        index = index[hood.coupled(index).any(axis=1)]
        if index.size == 0:
            continue
        candidates = batch.clip(twins(batch.q[index], plane_rad[index], with_mirror=with_mirror))
        n, k = candidates.shape[:2]
        flat = candidates.reshape(n * k, -1)
        rows = np.repeat(index, k)
        result = batch.evaluate(flat, rows)
        energy = hood.energy(batch, rows, flat) + result.soft_ft
        bound = np.maximum(batch.distance_ft[rows], keep_within_ft)
        allowed = result.hard_ok & (result.distance_ft <= bound)
        allowed[::k] = True  # the node itself always stays possible
        score = np.where(allowed, energy, np.inf).reshape(n, k)
        score[:, 0] = hood.energy(batch, index, batch.q[index]) + (
            batch.fitness[index] - batch.distance_ft[index]
        )
        best = np.argmin(score, axis=1)
        change = best > 0
        chosen = np.arange(n) * k + best
        picked = Evaluation(*(np.asarray(v)[chosen] for v in result))
        batch.commit(index, flat[chosen], picked, change)
        moved += int(change.sum())
    return moved
