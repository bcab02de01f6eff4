"""What a training run is given and what it tells: its settings (`TrainerSettings`,
with the allowed range of each), a warm start, its progress and the cancel callback.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import numpy as np

from emma.errors import ConfigurationError
from emma.training.es import StrategyParameters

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
