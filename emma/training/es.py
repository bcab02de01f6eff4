"""The per-node (1+1) evolution strategy and the damped-least-squares polish, vectorised.

A `Batch` holds one configuration per target (the trainer's nodes, or many copies of one
target) and advances all of them in the same numpy calls. The strategy is the paper's
(SPEC section 6): a population of one per node; each sweep mutates the joints one at a
time from the base outward; a mutation that improves the node's fitness is kept, one that
does not is discarded; joint j's step size is sigma0 * decay ** n_j with n_j the count of
its kept mutations; a node that fails `reset_after` sweeps in a row gets its step sizes
reset, one that fails `give_up_after` in a row is given up until the next pass.

The polish (our addition, not the paper's) takes damped-least-squares steps with the TCP
Jacobian, keeping a step only when it improves the fitness.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from emma.arm.kinematics import tcp_and_jacobian
from emma.arm.model import Model
from emma.arm.spec import N_POSITIONING
from emma.training.evaluation import points_and_clearance
from emma.training.profiles import Evaluation, Profile, evaluate, expand10


@dataclass
class Counters:
    """What a training run spent and how often the strategy stalled."""

    fk_evaluations: int = 0
    jacobian_evaluations: int = 0
    failures: int = 0
    resets: int = 0
    give_ups: int = 0

    def to_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class StrategyParameters(NamedTuple):
    """(1+1)-ES parameters: sigma0 (rad), decay per kept mutation, sweeps per pass,
    failed sweeps before a reset and before giving up, distance (ft) below which a node
    counts as converged and stops mutating."""

    sigma0_rad: float
    decay: float
    sweeps_per_pass: int
    reset_after: int
    give_up_after: int
    converged_ft: float


@dataclass
class Batch:
    """Configurations being trained, one per target (flat, `N` of them).

    targets: `(N, 3)` ft, world. free: `(10,)` bool, the positioning joints being trained
    (the mast is fixed on plane tables). q: `(N, 10)` rad. fitness, distance_ft, hard_ok:
    `(N,)` of the current configurations. kept: `(N, 10)` kept-mutation counts n_j.
    """

    model: Model
    profile: Profile
    targets: np.ndarray
    free: np.ndarray
    q: np.ndarray
    counters: Counters = field(default_factory=Counters)
    fitness: np.ndarray = field(init=False)
    distance_ft: np.ndarray = field(init=False)
    hard_ok: np.ndarray = field(init=False)
    kept: np.ndarray = field(init=False)
    lower: np.ndarray = field(init=False)
    upper: np.ndarray = field(init=False)
    joints: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.q = np.array(self.q, dtype=np.float64)
        self.lower = np.asarray(self.model.independent_lower[:N_POSITIONING])
        self.upper = np.asarray(self.model.independent_upper[:N_POSITIONING])
        self.joints = np.flatnonzero(self.free)
        self.kept = np.zeros(self.q.shape, dtype=np.int64)
        result = self.evaluate(self.q, np.arange(len(self.q)))
        self.fitness = result.fitness
        self.distance_ft = result.distance_ft
        self.hard_ok = result.hard_ok

    @property
    def size(self) -> int:
        return len(self.q)

    def evaluate(self, q: np.ndarray, index: np.ndarray) -> Evaluation:
        """Fitness of `q` `(n, 10)` for the targets of nodes `index` `(n,)`; counted."""
        self.counters.fk_evaluations += len(index)
        return evaluate(self.model, self.profile, q, self.targets[index])

    def clip(self, q: np.ndarray) -> np.ndarray:
        """`q` `(..., 10)` inside the joint limits."""
        return np.clip(q, self.lower, self.upper)

    def commit(
        self, index: np.ndarray, q: np.ndarray, result: Evaluation, keep: np.ndarray
    ) -> None:
        """Take `q[keep]` and its evaluation for nodes `index[keep]`."""
        chosen = index[keep]
        self.q[chosen] = q[keep]
        self.fitness[chosen] = result.fitness[keep]
        self.distance_ft[chosen] = result.distance_ft[keep]
        self.hard_ok[chosen] = result.hard_ok[keep]

    def forget(self, index: np.ndarray) -> None:
        """Mark nodes `index` as unsolved (fitness +inf) so any seed replaces them."""
        self.fitness[index] = np.inf
        self.hard_ok[index] = False
        self.distance_ft[index] = np.inf

    def reached(self, tolerance_ft: float) -> np.ndarray:
        """`(N,)` bool: hard constraints kept and TCP within `tolerance_ft`."""
        return self.hard_ok & (self.distance_ft <= tolerance_ft)


# ------------------------------------------------------------------ seeding


def random_configurations(
    batch: Batch, index: np.ndarray, rng: np.random.Generator, tries: int, mast: np.ndarray
) -> None:
    """Give nodes `index` random configurations, uniform in the limits of the free joints,
    keeping the first that keeps the hard constraints (else the best of `tries`).

    mast: `(N,)` the mast angle of fixed-mast nodes (rad).
    """
    best_q = batch.q[index].copy()
    best_fitness = np.full(len(index), np.inf)
    pending = np.ones(len(index), dtype=bool)
    for _ in range(max(tries, 1)):
        rows = np.flatnonzero(pending)
        if rows.size == 0:
            break
        q = np.zeros((rows.size, N_POSITIONING))
        q[:, 0] = mast[index[rows]]
        draw = rng.uniform(batch.lower, batch.upper, (rows.size, N_POSITIONING))
        q[:, batch.joints] = draw[:, batch.joints]
        result = batch.evaluate(q, index[rows])
        better = result.fitness < best_fitness[rows]
        best_q[rows[better]] = q[better]
        best_fitness[rows[better]] = result.fitness[better]
        pending[rows[result.hard_ok]] = False
    result = batch.evaluate(best_q, index)
    batch.commit(index, best_q, result, np.ones(len(index), dtype=bool))
    batch.kept[index] = 0


def adopt_best(batch: Batch, index: np.ndarray, candidates: np.ndarray, valid: np.ndarray) -> int:
    """Seed nodes `index` `(n,)` from candidate configurations `(n, K, 10)` where `valid`
    `(n, K)`: each node takes its best candidate if that beats its current fitness.

    Returns the number of nodes that took one. Their step sizes restart from sigma0.
    """
    n, k = valid.shape
    if n == 0 or not valid.any():
        return 0
    rows, cols = np.nonzero(valid)
    result = batch.evaluate(candidates[rows, cols], index[rows])
    score = np.full((n, k), np.inf)
    score[rows, cols] = result.fitness
    best = np.argmin(score, axis=1)
    best_score = score[np.arange(n), best]
    take = best_score < batch.fitness[index]
    if not take.any():
        return 0
    chosen = candidates[np.arange(n), best]
    result = batch.evaluate(chosen[take], index[take])
    batch.commit(index[take], chosen[take], result, np.ones(int(take.sum()), dtype=bool))
    batch.kept[index[take]] = 0
    return int(take.sum())


# ------------------------------------------------------------------ the (1+1)-ES


def mutate(
    batch: Batch, index: np.ndarray, joint: int, sigma_rad: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Trial configurations `(n, 10)`: nodes `index` with joint `joint` moved by
    N(0, sigma_rad) `(n,)`, clipped to its limits."""
    trial = batch.q[index].copy()
    step = sigma_rad * rng.standard_normal(len(index))
    trial[:, joint] = np.clip(trial[:, joint] + step, batch.lower[joint], batch.upper[joint])
    return trial


Accept = Callable[[np.ndarray, np.ndarray, Evaluation], np.ndarray]
"""accept(index `(n,)`, trial q `(n, 10)`, its evaluation) -> `(n,)` bool: keep the trial."""


def improves_fitness(batch: Batch) -> Accept:
    """The plain (1+1)-ES rule: keep a mutation that lowers the node's fitness."""

    def accept(index: np.ndarray, trial: np.ndarray, result: Evaluation) -> np.ndarray:
        return result.fitness < batch.fitness[index]

    return accept


def es_pass(
    batch: Batch,
    active: np.ndarray,
    parameters: StrategyParameters,
    rng: np.random.Generator,
    *,
    accept: Accept | None = None,
    kept: np.ndarray | None = None,
) -> int:
    """One pass of the (1+1)-ES over the `active` `(N,)` nodes; returns the kept mutations.

    Every sweep mutates each free joint once, base outward, for all nodes still in play;
    nodes leave the pass when converged (distance below `converged_ft`, a negative value
    never) or given up. `accept` replaces the keep-if-fitter rule (the co-evolution
    phases); `kept` `(N, 10)` the kept-mutation counts that set the step sizes.
    """
    p = parameters
    rule = accept or improves_fitness(batch)
    counts = batch.kept if kept is None else kept
    in_play = active.copy()
    failed = np.zeros(batch.size, dtype=np.int64)
    kept_total = 0
    for _ in range(p.sweeps_per_pass):
        in_play &= ~(batch.hard_ok & (batch.distance_ft <= p.converged_ft))
        index = np.flatnonzero(in_play)
        if index.size == 0:
            break
        improved = np.zeros(index.size, dtype=bool)
        for joint in batch.joints:
            sigma = p.sigma0_rad * p.decay ** counts[index, joint]
            trial = mutate(batch, index, int(joint), sigma, rng)
            result = batch.evaluate(trial, index)
            better = rule(index, trial, result)
            batch.commit(index, trial, result, better)
            counts[index[better], joint] += 1
            improved |= better
            kept_total += int(better.sum())
        failed[index] = np.where(improved, 0, failed[index] + 1)
        batch.counters.failures += int((~improved).sum())
        reset = index[failed[index] == p.reset_after]
        counts[reset] = 0
        batch.counters.resets += reset.size
        give_up = index[failed[index] >= p.give_up_after]
        in_play[give_up] = False
        batch.counters.give_ups += give_up.size
    return kept_total


# ------------------------------------------------------------------ damped least squares


CLEARANCE_MARGIN_FT = 0.05
"""The polish keeps the clearances this much above the required ones (feet)."""

FD_STEP_RAD = 1e-6


def _clearance_rows(
    batch: Batch, index: np.ndarray, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rows that push tank and self clearance back above the required + margin.

    Returns the rows `(n, 2, 10)` (d clearance / d q, ft/rad, by forward differences;
    zero where a clearance is comfortably kept) and their wanted changes `(n, 2)` (ft).
    """
    arm = batch.model.arm
    n = len(index)
    rows = np.zeros((n, 2, N_POSITIONING))
    change = np.zeros((n, 2))
    base = points_and_clearance(batch.model, expand10(q))
    batch.counters.fk_evaluations += n
    required = np.array([arm.tank_clearance_ft, arm.self_clearance_ft]) + CLEARANCE_MARGIN_FT
    shortfall = required - np.stack([base.tank_ft, base.self_ft], axis=-1)
    near = np.flatnonzero((shortfall > 0).any(axis=1))
    if near.size == 0:
        return rows, change
    joints = batch.joints
    probes = np.repeat(q[near, None, :], joints.size, axis=1)
    probes[:, np.arange(joints.size), joints] += FD_STEP_RAD
    result = points_and_clearance(batch.model, expand10(probes.reshape(-1, N_POSITIONING)))
    batch.counters.fk_evaluations += near.size * joints.size
    probed = np.stack([result.tank_ft, result.self_ft], axis=-1).reshape(near.size, -1, 2)
    at = np.stack([base.tank_ft[near], base.self_ft[near]], axis=-1)
    gradient = np.swapaxes((probed - at[:, None, :]) / FD_STEP_RAD, 1, 2)
    active = shortfall[near] > 0
    rows[near[:, None, None], np.arange(2)[None, :, None], joints[None, None, :]] = np.where(
        active[..., None], gradient, 0.0
    )
    change[near] = np.where(active, shortfall[near], 0.0)
    return rows, change


def damped_step(
    J: np.ndarray,
    error: np.ndarray,
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    free: np.ndarray,
    damping: float,
    bias: np.ndarray | None = None,
) -> np.ndarray:
    """Damped-least-squares joint steps `(n, 10)` (rad), respecting the joint limits.

    J: `(n, m, 10)` task rows (the TCP's 3, maybe more); error: `(n, m)` wanted task
    change; q: `(n, 10)`; lower, upper: `(10,)`; free: `(10,)` bool. Solves
    dq = J^T (J J^T + damping^2 I)^-1 e over the free joints; a joint the step would push
    through a limit is stopped there and the others solve for the rest (a few rounds of
    this active set), so a joint at a stop does not stall the step. `bias` `(n, 10)` is a
    wanted joint motion, kept where it does not change the tasks (its null-space part).
    """
    wanted = np.zeros_like(q) if bias is None else bias * free
    moving = np.broadcast_to(free, q.shape).copy()
    fixed = np.zeros_like(q)  # motion of the joints stopped at a limit
    step = fixed
    eye = np.eye(J.shape[1])
    for _ in range(LIMIT_ROUNDS):
        Jm = J * moving[:, None, :]
        b = np.where(moving, wanted, 0.0)
        rest = error - np.einsum("nij,nj->ni", J, fixed + b)
        JJt = Jm @ np.swapaxes(Jm, 1, 2) + (damping**2) * eye
        solved = np.einsum("nji,nj->ni", Jm, np.linalg.solve(JJt, rest[..., None])[..., 0])
        step = fixed + b + solved
        over = moving & ((q + step > upper) | (q + step < lower))
        if not over.any():
            break
        fixed = np.where(over, np.clip(q + step, lower, upper) - q, fixed)
        moving &= ~over
    return step


def dls_step(
    batch: Batch,
    index: np.ndarray,
    damping: float,
    bias: np.ndarray | None = None,
    *,
    clearance: bool = False,
) -> np.ndarray:
    """Joint steps `(n, 10)` (rad) moving the TCP of nodes `index` to their targets
    (`damped_step` with the TCP Jacobian). With `clearance`, a tank or self clearance
    near its minimum adds a row that lifts it back, so the step slides along the tank
    instead of stopping at it.
    """
    q = batch.q[index]
    tcp, J = tcp_and_jacobian(batch.model.arm, expand10(q))
    batch.counters.jacobian_evaluations += len(index)
    error = batch.targets[index] - tcp
    if clearance:
        rows, wanted_change = _clearance_rows(batch, index, q)
        J = np.concatenate([J, rows], axis=1)
        error = np.concatenate([error, wanted_change], axis=1)
    return damped_step(J, error, q, batch.lower, batch.upper, batch.free, damping, bias)


LIMIT_ROUNDS = 4

STEP_SCALES = (1.0, 0.5, 0.25)


def polish(
    batch: Batch,
    index: np.ndarray,
    iterations: int,
    damping: float,
    *,
    stop_margin_rad: float = 0.0,
    posture_gain: float = 0.0,
    done_ft: float = 1e-6,
) -> None:
    """Damped-least-squares iterations on nodes `index`, keeping only improving steps.

    Each iteration tries the step at scales 1, 1/2, 1/4 and keeps the best that lowers
    the fitness. In the null space of the TCP, joints are pushed off their stops (by
    `stop_margin_rad`) and pulled by `posture_gain` (fraction per iteration) towards the
    middle of their ranges, so that solutions found from different starts agree.
    """
    active = np.asarray(index)
    for _ in range(iterations):
        active = active[~(batch.hard_ok[active] & (batch.distance_ft[active] <= done_ft))]
        if active.size == 0:
            return
        q = batch.q[active]
        bias = posture_gain * (0.5 * (batch.lower + batch.upper) - q)
        if stop_margin_rad > 0:
            low = np.maximum(batch.lower + stop_margin_rad - q, 0.0)
            high = np.maximum(q - (batch.upper - stop_margin_rad), 0.0)
            bias = bias + low - high
        step = dls_step(batch, active, damping, bias, clearance=True)
        trials = np.stack([batch.clip(q + s * step) for s in STEP_SCALES], axis=1)
        n, k = trials.shape[:2]
        result = batch.evaluate(trials.reshape(n * k, -1), np.repeat(active, k))
        score = result.fitness.reshape(n, k)
        best = np.argmin(score, axis=1)
        rows = np.arange(n) * k + best
        chosen = Evaluation(*(np.asarray(v)[rows] for v in result))
        keep = chosen.fitness < batch.fitness[active]
        batch.commit(active, trials[np.arange(n), best], chosen, keep)
        active = active[keep]


def continuation(
    batch: Batch,
    index: np.ndarray,
    start_q: np.ndarray,
    start_ft: np.ndarray,
    steps: int,
    iterations: int,
    damping: float,
    *,
    stop_margin_rad: float = 0.0,
) -> Batch:
    """Carry configurations `start_q` `(n, 10)`, which reach `start_ft` `(n, 3)`, to the
    targets of nodes `index` `(n,)` in `steps` equal moves of the target, polishing at
    each (no posture pull, so each stays close to where it came from).

    Returns a batch of the `n` results (targets: those of `index`), counted in `batch`'s
    counters. A jump of a whole grid step can leave the polish's basin where the arm is
    near its limits; short moves keep it on the same branch of solutions.
    """
    end_ft = batch.targets[index]
    moved = Batch(
        batch.model, batch.profile, start_ft, batch.free, start_q, counters=batch.counters
    )
    everyone = np.arange(moved.size)
    for k in range(1, steps + 1):
        moved.targets = start_ft + (end_ft - start_ft) * (k / steps)
        result = moved.evaluate(moved.q, everyone)
        moved.commit(everyone, moved.q.copy(), result, np.ones(moved.size, dtype=bool))
        polish(moved, everyone, iterations, damping, stop_margin_rad=stop_margin_rad)
    return moved
