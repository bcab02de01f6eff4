"""Training IK tables: the paper's (1+1)-ES and co-evolution, then our improvements.

`train(model, grid, profile=..., settings=..., seed=...)` returns a `Table`. A run is:

1. seeding: ``walk`` (ours: solve one anchor near the middle of the grid from many random
   starts and grow its region through the grid by continuation, each node starting from a
   solved neighbour and polished onto its target without a posture pull, or carried there
   in short moves of the target, so that all it reaches lie on one branch of solutions;
   then anchors spread over the nodes still unreached), ``neighbour`` (the paper: random
   legal starts, and at every pass an unreached node may take a reached neighbour's
   solution) or ``random``;
2. solve passes of the (1+1)-ES (`emma.training.es`) on the nodes not yet converged, each followed
   by a damped-least-squares polish when ``polish`` is on (ours);
3. reachability (ours): nodes still unreached are tried by least squares from random
   starts (`emma.training.reachability`); only if that fails too are they marked unreachable;
4. co-evolution (`emma.training.coevolution`): ``alternating`` (the paper), ``penalty_strict``,
   ``penalty_relaxed``, ``both``, ``smooth`` (ours) or ``none``. ``smooth`` also offers
   every node its exact symmetric twins (`emma.arm.symmetry`), leaves uncoupled the seams
   between regions of different walks (another branch: pulling them together would bend
   both), moves nodes across a seam when that leaves fewer joint steps over 10 deg, and
   pulls the yaws and the wrist roll towards the plane;
5. a final polish of the TCP (ours) and the table, checked with the model's own FK and
   legality.

All nodes advance together in each numpy call; the mast stays 0 on plane tables. The same
model, grid, profile, settings and seed give the same arrays, bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields, replace
from datetime import UTC, datetime
from typing import Any, Literal

import numpy as np

from emma.arm.kinematics import wrap_angle
from emma.arm.model import Model
from emma.arm.spec import N_POSITIONING
from emma.arm.symmetry import mirror_preserves_legality
from emma.errors import CancelledError, ConfigurationError
from emma.tables.grid import Grid, inside_tank
from emma.tables.table import Reason, Table, model_meta, neighbour_penalty
from emma.training.coevolution import (
    STRATEGIES,
    Neighbourhood,
    penalty_rule,
    smooth_pass,
    twin_pass,
)
from emma.training.es import (
    Batch,
    StrategyParameters,
    adopt_best,
    continuation,
    es_pass,
    polish,
    random_configurations,
)
from emma.training.profiles import Profile, evaluate, expand10, get_profile
from emma.training.reachability import second_opinion
from emma.world.impact import table_impact

Seeding = Literal["walk", "neighbour", "random"]
SEEDINGS: tuple[Seeding, ...] = ("walk", "neighbour", "random")
Coevolution = Literal["none", "smooth", "alternating", "penalty_strict", "penalty_relaxed", "both"]
COEVOLUTIONS: tuple[Coevolution, ...] = (
    "none",
    "smooth",
    "alternating",
    "penalty_strict",
    "penalty_relaxed",
    "both",
)
SCHEDULES = ("default", "paper", "independent")


def _check_range(name: str, value: float, low: float, high: float, unit: str = "") -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and low <= value <= high):
        raise ConfigurationError(f"{name} must be in {low:g} .. {high:g}{unit}; got {value!r}")


def _check_choice(name: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigurationError(f"{name} must be one of {', '.join(allowed)}; got {value!r}")


SETTING_RANGES: dict[str, tuple[float, float]] = {
    "tolerance_ft": (1e-4, 1.0),
    "sigma0_deg": (0.01, 90.0),
    "decay": (0.5, 0.9999),
    "sweeps_per_pass": (1, 1000),
    "reset_after": (1, 1000),
    "give_up_after": (1, 1000),
    "solve_passes": (1, 10000),
    "stall_passes": (1, 10000),
    "polish_iterations": (1, 100),
    "coevolution_passes": (0, 10000),
    "coevolution_stall_passes": (0, 10000),
    "reachability_restarts": (1, 1000),
    "random_tries": (1, 1000),
    "converged_ft": (0.0, 1.0),
    "damping": (1e-3, 100.0),
    "relaxed_distance_ft": (0.0, 10.0),
    "step_bound_deg": (0.0, 180.0),
    "step_excess_weight": (0.0, 1000.0),
    "plane_weight": (0.0, 100.0),
}
"""The allowed range of each numeric `TrainerSettings` field (the API's schema says so too)."""
WHOLE_SETTINGS = frozenset(
    {
        "sweeps_per_pass",
        "reset_after",
        "give_up_after",
        "solve_passes",
        "stall_passes",
        "polish_iterations",
        "coevolution_passes",
        "coevolution_stall_passes",
        "reachability_restarts",
        "random_tries",
    }
)
SETTING_UNITS = {
    "tolerance_ft": " ft",
    "sigma0_deg": " deg",
    "converged_ft": " ft",
    "damping": " ft/rad",
    "relaxed_distance_ft": " ft",
    "step_bound_deg": " deg",
}


@dataclass(frozen=True)
class TrainerSettings:
    """Parameters of a training run (feet, degrees). `preset(name)` gives the schedules.

    tolerance_ft: a node is reached within this TCP distance (default 1 inch).
    sigma0_deg, decay: step size of a joint is sigma0 * decay ** (its kept mutations).
    sweeps_per_pass: ES sweeps over the joints per pass; reset_after / give_up_after:
    failed sweeps in a row before a node's step sizes are reset / it is given up until
    the next pass. converged_ft: a node this close stops mutating in distance passes.
    seeding: "walk", "neighbour" or "random". solve_passes: most distance passes;
    stall_passes: stop after this many passes that reach no new node.
    polish: damped-least-squares polish after each pass and at the end; polish_iterations,
    damping (ft/rad) its parameters.
    coevolution: the strategy; coevolution_passes: its passes (for "alternating", rounds
    of one penalty and one distance pass); coevolution_stall_passes: a paper strategy
    stops once this many passes in a row neither lowered the mean penalty by 0.1 % nor
    reached another node (0: it runs all its passes); relaxed_distance_ft: how far a relaxed penalty
    move may take a node from its target. step_bound_deg, step_excess_weight: the smoothing
    weighs a joint step to a neighbour beyond the bound this much more (per its excess);
    plane_weight: its pull of the yaws and the wrist roll towards the plane (0 = none).
    reachability: try unreached nodes by least squares; reachability_restarts: random
    starts per node. random_tries: draws to find a legal random start.
    """

    tolerance_ft: float = 1.0 / 12.0
    sigma0_deg: float = 10.0
    decay: float = 0.9
    sweeps_per_pass: int = 10
    reset_after: int = 3
    give_up_after: int = 6
    converged_ft: float = 0.01
    seeding: Seeding = "walk"
    solve_passes: int = 30
    stall_passes: int = 4
    polish: bool = True
    polish_iterations: int = 8
    damping: float = 0.5
    coevolution: Coevolution = "smooth"
    coevolution_passes: int = 200
    coevolution_stall_passes: int = 0
    step_bound_deg: float = 5.0
    step_excess_weight: float = 20.0
    plane_weight: float = 0.1
    relaxed_distance_ft: float = 0.5 / 12.0
    reachability: bool = True
    reachability_restarts: int = 4
    random_tries: int = 32

    def __post_init__(self) -> None:
        for name, (low, high) in SETTING_RANGES.items():
            value = getattr(self, name)
            if name in WHOLE_SETTINGS and (isinstance(value, bool) or not isinstance(value, int)):
                raise ConfigurationError(f"{name} must be a whole number; got {value!r}")
            _check_range(name, value, low, high, SETTING_UNITS.get(name, ""))
        if self.give_up_after < self.reset_after:
            raise ConfigurationError(
                f"give_up_after ({self.give_up_after}) must be at least reset_after "
                f"({self.reset_after})"
            )
        _check_choice("seeding", self.seeding, SEEDINGS)
        _check_choice("coevolution", self.coevolution, COEVOLUTIONS)
        for name in ("polish", "reachability"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigurationError(f"{name} must be true or false")

    def to_dict(self) -> dict[str, Any]:
        """Plain data for JSON."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainerSettings:
        """Settings from JSON data; unknown fields are refused, naming the allowed ones."""
        allowed = {f.name for f in fields(cls)}
        unknown = set(data) - allowed
        if unknown:
            raise ConfigurationError(
                f"unknown trainer settings {sorted(unknown)}; allowed: {sorted(allowed)}"
            )
        return cls(**data)

    @classmethod
    def preset(cls, name: str) -> TrainerSettings:
        """A named schedule: "default" (ours), "paper" (the paper's method, none of our
        additions) or "independent" (ours without co-evolution: each node on its own)."""
        if name == "default":
            return cls()
        if name == "paper":
            return cls(
                seeding="neighbour",
                polish=False,
                reachability=False,
                converged_ft=0.25 / 12.0,
                solve_passes=200,
                stall_passes=20,
                coevolution="alternating",
                coevolution_passes=20,
                relaxed_distance_ft=2.0 / 12.0,
            )
        if name == "independent":
            return cls(seeding="random", coevolution="none")
        raise ConfigurationError(f"unknown schedule {name!r}; known: {', '.join(SCHEDULES)}")

    @property
    def strategy(self) -> StrategyParameters:
        """The (1+1)-ES parameters of the distance passes."""
        return StrategyParameters(
            sigma0_rad=math.radians(self.sigma0_deg),
            decay=self.decay,
            sweeps_per_pass=self.sweeps_per_pass,
            reset_after=self.reset_after,
            give_up_after=self.give_up_after,
            converged_ft=self.converged_ft,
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


@dataclass(frozen=True)
class TrainingProgress:
    """Where a training run is; reported at least once per pass (feet, radians, degrees).

    pass_number counts every pass of every phase; phase names the phase ("seed", "solve",
    "reachability", "coevolution:<strategy>", "polish", "done"); nodes_reached of
    nodes_total (inside the tank); best_distance_ft and mean_distance_ft over those nodes
    (unreached ones included); penalty_mean_rad over reached nodes (the paper's penalty,
    equation (1): a node's summed joint-space distances to its reached neighbours);
    max_step_deg the largest per-joint difference between neighbouring reached nodes
    (mast excluded), mean_step_deg the mean over reached nodes of each one's largest step
    to a neighbour. A tiled run (`emma.training.tiles`) reports once per tile done (phase "tiles"):
    tiles_done of tiles_total, nodes_done the nodes of those tiles (0 when not tiled).
    """

    pass_number: int
    phase: str
    nodes_reached: int
    nodes_total: int
    best_distance_ft: float
    mean_distance_ft: float
    penalty_mean_rad: float
    max_step_deg: float
    fk_evaluations: int
    elapsed_s: float
    mean_step_deg: float = 0.0
    tiles_done: int = 0
    tiles_total: int = 0
    nodes_done: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


ProgressCallback = Callable[[TrainingProgress], None]
CancelCallback = Callable[[], bool]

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


@dataclass(frozen=True)
class WarmStart:
    """Configurations to start from (incremental retraining, a tile's halo): per grid
    node, `q10` `grid.shape + (10,)` (rad) where `given` `grid.shape`; nodes where `fixed`
    keep theirs through every phase (the boundary the others are trained against).
    grow: seed the other nodes by walk seeding grown from the given ones (continuation,
    so that they stay on the given nodes' branch), rather than from their own start.
    region: `grid.shape` int, the region (branch of solutions) of each given node, for the
    seams and branch moves of the co-evolution (default: all one region)."""

    q10: np.ndarray
    given: np.ndarray
    fixed: np.ndarray
    grow: bool = False
    region: np.ndarray | None = None


class _Run:
    """The state of one training run (the only stateful part of training)."""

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

    def solve(self) -> None:
        """Distance passes of the (1+1)-ES until every node is reached or progress stalls."""
        s = self.settings
        if self.warm is not None:
            self.warm_start()
            if self.warm.grow:
                self.walk(from_given=True)
        elif s.seeding == "walk":
            self.walk()
        else:
            random_configurations(
                self.batch, np.arange(self.batch.size), self.rng, s.random_tries, self.mast
            )
            self.report("seed")
        best_reached, stalled = int(self.reached().sum()), 0
        for _ in range(s.solve_passes):
            converged = self.batch.hard_ok & (self.batch.distance_ft <= s.converged_ft)
            converged |= self.fixed
            if converged.all():
                break
            if s.seeding != "random":
                taken = self.seed_from_neighbours(np.flatnonzero(~self.reached()))
                self.polish(taken)
            es_pass(self.batch, ~converged, s.strategy, self.rng)
            self.polish(np.flatnonzero(~converged))
            self.report("solve")
            reached = int(self.reached().sum())
            stalled = 0 if reached > best_reached else stalled + 1
            best_reached = max(best_reached, reached)
            if stalled >= s.stall_passes:
                break

    def prove(self) -> None:
        """The second method on the nodes still unreached; set their reasons."""
        pending = np.flatnonzero(~self.reached())
        self._classify(pending)
        if not self.settings.reachability or pending.size == 0:
            return
        result = second_opinion(
            self.model,
            self.profile,
            self.batch.targets[pending],
            self.batch.q[pending],
            self.free,
            tolerance_ft=self.tolerance,
            restarts=self.settings.reachability_restarts,
            seed=int(self.rng.integers(2**31)),
        )
        self.extra_evaluations += result.fk_evaluations
        found = result.reached
        if found.any():
            index = pending[found]
            evaluation = self.batch.evaluate(result.q10[found], index)
            self.batch.commit(index, result.q10[found], evaluation, np.ones(index.size, bool))
            self.batch.kept[index] = 0
            self.polish(index)
        self.reason[pending[~found]] = result.reason[~found]
        self.proven[pending[~found]] = True
        self.report("reachability")

    def _classify(self, index: np.ndarray) -> None:
        """Reasons from the best configuration found (used without the second method)."""
        arm = self.model.arm
        result = evaluate(self.model, self.profile, self.batch.q[index], self.batch.targets[index])
        reason = np.full(index.size, Reason.OUT_OF_REACH, dtype=np.int8)
        reason[~result.hard_ok] = Reason.PROFILE
        reason[result.self_ft < arm.self_clearance_ft] = Reason.SELF_CLEARANCE
        reason[result.tank_ft < arm.tank_clearance_ft] = Reason.TANK_CLEARANCE
        self.reason[index] = reason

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

    def _mean_penalty(self) -> float:
        reached = self.reached()
        members = Neighbourhood(self.hood.neighbours, self.hood.colour, reached)
        penalty = members.all_penalties(self.batch)[reached]
        return float(penalty.mean()) if penalty.size else 0.0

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

    def finish(self) -> Table:
        """The last polish and the table, checked with the model's own FK and legality."""
        if self.settings.polish:
            self.polish(
                np.flatnonzero(self.reached() & ~self.fixed), posture=False, off_stops=False
            )
            self.report("polish")
        grid, model = self.grid, self.model
        q10 = np.zeros((grid.size, N_POSITIONING))
        q10[self.nodes] = self.batch.q
        q20 = expand10(self.batch.q)
        error = np.linalg.norm(model.tcp(q20) - self.batch.targets, axis=-1)
        final = evaluate(model, self.profile, self.batch.q, self.batch.targets)
        ok = final.hard_ok & model.is_legal(q20) & (error <= self.tolerance)
        still = np.flatnonzero(~ok)
        self._classify(still[~self.proven[still]])
        reason = np.full(grid.size, Reason.OUTSIDE_TANK, dtype=np.int8)
        reason[self.nodes] = np.where(ok, Reason.REACHED, self.reason)
        error_ft = np.full(grid.size, np.nan)
        error_ft[self.nodes] = error
        reached = (reason == Reason.REACHED).reshape(grid.shape)
        q10 = q10.reshape(*grid.shape, N_POSITIONING)
        meta = {
            **model_meta(model),
            "profile": self.profile.to_dict(),
            "settings": self.settings.to_dict(),
            "seed": self.seed,
            "tolerance_ft": self.tolerance,
            "duration_s": time.perf_counter() - self.started,
            "fk_evaluations": self.fk_evaluations(),
            "counters": {
                **self.batch.counters.to_dict(),
                "reachability_evaluations": self.extra_evaluations,
                "passes": self.pass_number,
                "coevolution_reverted": self.reverted,
                "seam_edges": self.seams,
                "branch_moves": self.branch_moves,
            },
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        table = Table(
            grid=grid,
            q10=q10,
            reached=reached,
            error_ft=error_ft.reshape(grid.shape),
            penalty=neighbour_penalty(grid, q10, reached),
            reason=reason.reshape(grid.shape),
            meta=meta,
        )
        self.report("done")
        return replace(table, meta={**meta, "stats": table.stats()})


def checked_inputs(
    grid: Grid, profile: str | Profile, settings: TrainerSettings | None, seed: int
) -> tuple[Profile, TrainerSettings]:
    """The profile and settings of a training run; raises `ConfigurationError` for a bad
    seed or a grid with no node inside the tank (shared by `train` and tiled training)."""
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ConfigurationError(f"seed must be a whole number >= 0; got {seed!r}")
    if grid.n_inside == 0:
        raise ConfigurationError("the grid has no node inside the tank; nothing to train")
    return get_profile(profile), settings or TrainerSettings()


def train(
    model: Model,
    grid: Grid,
    *,
    profile: str | Profile = "default",
    settings: TrainerSettings | None = None,
    seed: int = 0,
    progress: ProgressCallback | None = None,
    cancel: CancelCallback | None = None,
    warm_start: WarmStart | None = None,
) -> Table:
    """Train an IK table for `grid` (see the module's docstring for the phases).

    warm_start: start from given configurations instead of seeding, and keep the fixed
    ones (incremental retraining: `retrain_for_world`).

    progress: called with a `TrainingProgress` at least once per pass. cancel: polled
    between passes; when it returns True, `CancelledError` is raised and nothing is kept.
    """
    chosen, chosen_settings = checked_inputs(grid, profile, settings, seed)
    run = _Run(model, grid, chosen, chosen_settings, seed, progress, cancel, warm_start)
    run.solve()
    run.prove()
    run.coevolve()
    return run.finish()


# ------------------------------------------------------------------ incremental retraining


@dataclass(frozen=True)
class RetrainReport:
    """What `retrain_for_world` did: nodes invalidated by the change, newly free, newly
    blocked, retrained, held fixed as their boundary, and kept from the old table."""

    invalidated: int
    freed: int
    blocked: int
    retrained: int
    fixed: int
    kept: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _dilate(neighbours: np.ndarray, mask: np.ndarray, rings: int) -> np.ndarray:
    out = mask.copy()
    for _ in range(rings):
        grown = out.copy()
        valid = neighbours >= 0
        grown |= (out[np.maximum(neighbours, 0)] & valid).any(axis=1)
        out = grown
    return out


def retrain_for_world(
    old_model: Model,
    model: Model,
    old: Table,
    *,
    profile: str | Profile = "default",
    settings: TrainerSettings | None = None,
    seed: int = 0,
    halo: int = 1,
    progress: ProgressCallback | None = None,
    cancel: CancelCallback | None = None,
) -> tuple[Table, RetrainReport]:
    """The table `old` (trained for `old_model`) retrained for `model`, another world of
    the same arm and tank: only the nodes whose legality or neighbourhood changed.

    Changed: the reached nodes the new contents invalidate (`emma.world.impact.table_impact`),
    the nodes the old contents blocked and the new ones free, the nodes the new ones block.
    Retrained: those and `halo` rings of neighbours round them (and old unreached nodes
    there), started from the old configurations where those are still legal, trained
    against one more ring of old nodes held fixed; every other node keeps its old answer,
    which stays legal. Returns the table and a report.
    """
    started = time.perf_counter()
    grid = old.grid
    nodes = grid.nodes.reshape(-1, 3)
    if grid.kind == "plane":
        raise ConfigurationError("incremental retraining is for 3-D (volume) tables")
    base = old.grid.inside.reshape(-1) | ~inside_tank(old_model, nodes)
    inside = base & inside_tank(model, nodes)
    every = grid.with_inside(np.ones(grid.shape, dtype=bool)).neighbour_table
    reached_old = old.reached.reshape(-1)
    invalid = np.zeros(grid.size, dtype=bool)
    invalid[table_impact(old, model).nodes] = True
    freed = inside & ~old.grid.inside.reshape(-1)
    blocked = old.grid.inside.reshape(-1) & ~inside
    changed = invalid | freed | blocked
    retrain = _dilate(every, changed, halo) & inside
    retrain |= _dilate(every, changed, halo + 1) & inside & ~reached_old
    usable = reached_old & ~invalid & inside
    fixed = _dilate(every, retrain, 1) & ~retrain & usable
    warm = WarmStart(
        q10=old.q10,
        given=(usable & (retrain | fixed)).reshape(grid.shape),
        fixed=fixed.reshape(grid.shape),
    )
    part = train(
        model,
        grid.with_inside((retrain | fixed).reshape(grid.shape)),
        profile=profile,
        settings=settings,
        seed=seed,
        progress=progress,
        cancel=cancel,
        warm_start=warm,
    )
    q10 = old.q10.reshape(-1, N_POSITIONING).copy()
    reached = usable.copy()
    error = old.error_ft.reshape(-1).copy()
    reason = old.reason.reshape(-1).copy()
    reason[~inside] = Reason.OUTSIDE_TANK
    error[~inside] = np.nan
    reason[invalid] = Reason.TANK_CLEARANCE
    take = np.flatnonzero(retrain)
    q10[take] = part.q10.reshape(-1, N_POSITIONING)[take]
    reached[take] = part.reached.reshape(-1)[take]
    error[take] = part.error_ft.reshape(-1)[take]
    reason[take] = part.reason.reshape(-1)[take]
    new_grid = grid.with_inside(inside.reshape(grid.shape))
    reached_grid = reached.reshape(grid.shape)
    q10_grid = q10.reshape(*grid.shape, N_POSITIONING)
    seconds = time.perf_counter() - started
    report = RetrainReport(
        invalidated=int(invalid.sum()),
        freed=int(freed.sum()),
        blocked=int(blocked.sum()),
        retrained=int(retrain.sum()),
        fixed=int(fixed.sum()),
        kept=int((usable & ~retrain).sum()),
        seconds=seconds,
    )
    meta = {
        **old.meta,
        **model_meta(model),
        "duration_s": seconds,
        "incremental": {**report.to_dict(), "from_checksum": old.meta.get("checksum_sha256")},
    }
    table = Table(
        grid=new_grid,
        q10=q10_grid,
        reached=reached_grid,
        error_ft=error.reshape(grid.shape),
        penalty=neighbour_penalty(new_grid, q10_grid, reached_grid),
        reason=reason.reshape(grid.shape).astype(np.int8),
        meta=meta,
    )
    return table, report
