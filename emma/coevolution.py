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
the node; a move is kept when it lowers the node's squared neighbour distances.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from emma.es import Accept, Batch, dls_step
from emma.profiles import Evaluation

Strategy = Literal["penalty_strict", "penalty_relaxed", "both"]
STRATEGIES: tuple[Strategy, ...] = ("penalty_strict", "penalty_relaxed", "both")

MIN_STEP_FRACTION = 1.0 / 64.0
MAX_STEP_FRACTION = 1.9  # over-relaxation: faster than plain Gauss-Seidel, still stable


class Neighbourhood:
    """Neighbours of the batch's nodes and which nodes are members.

    neighbours: `(N, K)` batch indices, -1 where there is none. colour: `(N,)` 0/1.
    members: `(N,)` bool, the nodes whose configurations count.
    """

    def __init__(self, neighbours: np.ndarray, colour: np.ndarray, members: np.ndarray) -> None:
        self.neighbours = neighbours
        self.colour = colour
        self.members = members.copy()

    def valid(self, index: np.ndarray) -> np.ndarray:
        """`(n, K)` bool: neighbour slot k of node index[i] is a member."""
        nb = self.neighbours[index]
        return (nb >= 0) & self.members[np.maximum(nb, 0)]

    def differences(self, batch: Batch, index: np.ndarray, q: np.ndarray) -> np.ndarray:
        """q of the neighbours minus `q` `(n, 10)`: `(n, K, 10)` (rad)."""
        return batch.q[np.maximum(self.neighbours[index], 0)] - q[:, None, :]

    def penalty(self, batch: Batch, index: np.ndarray, q: np.ndarray) -> np.ndarray:
        """SPEC penalty `(n,)`: sum of joint-space distances (rad) from `q` to the members
        among the neighbours of nodes `index`."""
        d = np.linalg.norm(self.differences(batch, index, q), axis=-1)
        return np.where(self.valid(index), d, 0.0).sum(axis=1)

    def energy(self, batch: Batch, index: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Sum of squared joint-space distances (rad²) to the member neighbours `(n,)`."""
        d = self.differences(batch, index, q)
        return np.where(self.valid(index), np.einsum("nkj,nkj->nk", d, d), 0.0).sum(axis=1)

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
        index = np.flatnonzero(hood.members & (hood.colour == colour))
        if index.size == 0:
            continue
        valid = hood.valid(index)
        index, valid = index[valid.any(axis=1)], valid[valid.any(axis=1)]
        if index.size == 0:
            continue
        q = batch.q[index]
        d = hood.differences(batch, index, q)
        mean_offset = (d * valid[..., None]).sum(axis=1) / valid.sum(axis=1, keepdims=True)
        bias = step_fraction[index, None] * mean_offset
        trial = batch.clip(q + dls_step(batch, index, damping, bias, clearance=True))
        result = batch.evaluate(trial, index)
        # Members keep the hard constraints, so their fitness is distance + soft cost.
        soft = batch.fitness[index] - batch.distance_ft[index]
        before = hood.energy(batch, index, q) + soft
        after = hood.energy(batch, index, trial) + result.soft_ft
        keep = result.hard_ok & (result.distance_ft <= keep_within_ft) & (after < before)
        batch.commit(index, trial, result, keep)
        step_fraction[index] = np.where(
            keep,
            np.minimum(step_fraction[index] * 1.5, MAX_STEP_FRACTION),
            np.maximum(step_fraction[index] * 0.5, MIN_STEP_FRACTION),
        )
        kept_total += int(keep.sum())
    return kept_total
