"""Constraint profiles and the training fitness (vectorised over configurations).

Fitness = TCP distance to the node (ft) + soft constraint costs, and a configuration that
breaks a hard constraint scores `HARD_OFFSET_FT` plus its violation, so it loses to every
configuration that keeps them. Legality (joint limits, tank and self clearance; SPEC
section 3) is always hard. The profile adds:

- "stay off the hard stops": every positioning joint at least `stop_margin_deg` from its
  limits (soft by default, the mast excepted on plane tables where it is fixed at 0);
- "no part of the arm lower than the TCP" (optional): every chain point above the TCP;
- "gripper pointing down" (optional): the gripper axis within `gripper_down_deg` of -z.

Each optional term is "off", "soft" (cost `weight_ft_per_unit * violation`) or "hard".
Profiles are named and stored in a table's metadata (`to_dict` / `from_dict`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal, NamedTuple

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import INDEPENDENT_OF_JOINT, N_POSITIONING
from emma.errors import ConfigurationError
from emma.training.evaluation import points_and_clearance

Mode = Literal["off", "soft", "hard"]
MODES: tuple[Mode, ...] = ("off", "soft", "hard")

HARD_OFFSET_FT = 1000.0
"""Fitness added to a configuration that breaks a hard constraint (ft): more than any distance."""

HARD_SLOPE_FT = 100.0
"""Fitness per unit of hard violation (ft per ft or per rad), so violations shrink."""


@dataclass(frozen=True)
class Profile:
    """A named set of constraints on the trained configurations (degrees where angular).

    stop_margin_deg: wanted distance of each positioning joint from its limits.
    stop_margin: mode of that term; stop_weight_ft_per_rad: its soft cost slope.
    tcp_lowest: mode of "no part of the arm lower than the TCP"; weight in ft per ft.
    gripper_down_deg: allowed angle of the gripper axis from straight down;
    gripper_down: mode of that term; gripper_weight_ft_per_rad: its soft cost slope.
    """

    name: str = "default"
    stop_margin_deg: float = 2.0
    stop_margin: Mode = "soft"
    stop_weight_ft_per_rad: float = 0.5
    tcp_lowest: Mode = "off"
    tcp_lowest_weight_ft_per_ft: float = 0.5
    gripper_down_deg: float = 30.0
    gripper_down: Mode = "off"
    gripper_weight_ft_per_rad: float = 0.5

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("-", "").replace("_", "").isalnum():
            raise ConfigurationError(
                f"profile name must be letters, digits, '-' or '_'; got {self.name!r}"
            )
        for label in ("stop_margin", "tcp_lowest", "gripper_down"):
            value = getattr(self, label)
            if value not in MODES:
                raise ConfigurationError(
                    f"profile {label} must be one of {', '.join(MODES)}; got {value!r}"
                )
        if not 0.0 <= self.stop_margin_deg <= 10.0:
            raise ConfigurationError(
                f"stop_margin_deg must be in 0 .. 10 deg; got {self.stop_margin_deg}"
            )
        if not 0.0 < self.gripper_down_deg <= 180.0:
            raise ConfigurationError(
                f"gripper_down_deg must be in (0, 180] deg; got {self.gripper_down_deg}"
            )
        weights = (
            self.stop_weight_ft_per_rad,
            self.tcp_lowest_weight_ft_per_ft,
            self.gripper_weight_ft_per_rad,
        )
        if not all(math.isfinite(w) and 0.0 <= w <= 100.0 for w in weights):
            raise ConfigurationError("profile weights must be in 0 .. 100 ft per unit")

    def to_dict(self) -> dict[str, Any]:
        """Plain data for JSON (degrees, ft)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Profile:
        """The inverse of `to_dict`; unknown keys are refused with the allowed ones."""
        allowed = set(cls.__dataclass_fields__)
        unknown = set(data) - allowed
        if unknown:
            raise ConfigurationError(
                f"unknown profile fields {sorted(unknown)}; allowed: {sorted(allowed)}"
            )
        return cls(**data)


def gripper_from_down_rad(points: np.ndarray) -> np.ndarray:
    """The gripper's angle from straight down `(...)` rad, from the chain points
    `(..., 13, 3)` of configurations (its axis: the last link)."""
    axis = points[..., -1, :] - points[..., -2, :]
    down = -axis[..., 2] / np.maximum(np.linalg.norm(axis, axis=-1), 1e-12)
    return np.arccos(np.clip(down, -1.0, 1.0))


PROFILES: dict[str, Profile] = {
    "default": Profile(),
    "no-margin": Profile(name="no-margin", stop_margin="off"),
    "tcp-lowest": Profile(name="tcp-lowest", tcp_lowest="hard"),
    "gripper-down": Profile(name="gripper-down", gripper_down="hard", gripper_down_deg=30.0),
    "strict": Profile(name="strict", stop_margin="hard", tcp_lowest="hard"),
}
"""The named profiles; `get_profile(name)` looks one up."""


def get_profile(name: str | Profile) -> Profile:
    """The named profile (a `Profile` passes through); ConfigurationError lists the names."""
    if isinstance(name, Profile):
        return name
    try:
        return PROFILES[name]
    except KeyError:
        raise ConfigurationError(
            f"unknown constraint profile {name!r}; known: {', '.join(PROFILES)}"
        ) from None


# ------------------------------------------------------------------ fitness

# 20 joints from the 10 positioning joints, gripper (independent 10) read as 0.
_EXPAND_10 = np.array([min(i, N_POSITIONING) for i in INDEPENDENT_OF_JOINT])


def expand10(q10: np.ndarray) -> np.ndarray:
    """Positioning joints `(..., 10)` -> the 20 joint angles `(..., 20)`, gripper closed (rad)."""
    padded = np.concatenate([q10, np.zeros((*q10.shape[:-1], 1))], axis=-1)
    return padded[..., _EXPAND_10]


class Evaluation(NamedTuple):
    """Per configuration `(N,)`, feet unless named: fitness (lower is better); distance_ft
    from TCP to target; hard_ok (legal and every hard profile term kept); soft_ft (the soft
    costs); tank_ft, self_ft clearances (self capped at 1 ft); tcp `(N, 3)`."""

    fitness: np.ndarray
    distance_ft: np.ndarray
    hard_ok: np.ndarray
    soft_ft: np.ndarray
    tank_ft: np.ndarray
    self_ft: np.ndarray
    tcp: np.ndarray


def profile_terms(
    model: Model, profile: Profile, q10: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The profile's constraint terms of configurations `q10` `(N, 10)` with chain points
    `(N, 13, 3)`: (soft cost in ft `(N,)`, hard violation `(N,)`, 0 when kept)."""
    lower = model.independent_lower[:N_POSITIONING]
    upper = model.independent_upper[:N_POSITIONING]
    soft = np.zeros(q10.shape[0])
    hard = np.zeros(q10.shape[0])

    def add(mode: Mode, violation: np.ndarray, weight: float) -> None:
        nonlocal soft, hard
        if mode == "soft":
            soft = soft + weight * violation
        elif mode == "hard":
            hard = hard + violation

    if profile.stop_margin != "off" and profile.stop_margin_deg > 0:
        margin = math.radians(profile.stop_margin_deg)
        intrusion = np.maximum(margin - (q10 - lower), 0.0) + np.maximum(
            margin - (upper - q10), 0.0
        )
        add(profile.stop_margin, intrusion.sum(axis=-1), profile.stop_weight_ft_per_rad)
    if profile.tcp_lowest != "off":
        below = points[:, -1, 2] - points[:, 1:-1, 2].min(axis=-1)
        add(profile.tcp_lowest, np.maximum(below, 0.0), profile.tcp_lowest_weight_ft_per_ft)
    if profile.gripper_down != "off":
        angle = gripper_from_down_rad(points)
        excess = np.maximum(angle - math.radians(profile.gripper_down_deg), 0.0)
        add(profile.gripper_down, excess, profile.gripper_weight_ft_per_rad)
    return soft, hard


def evaluate(model: Model, profile: Profile, q10: np.ndarray, targets: np.ndarray) -> Evaluation:
    """Fitness of configurations `q10` `(N, 10)` (rad) for targets `(N, 3)` (ft, world).

    Joint limits are assumed kept (the trainer clips to them); the final legality test of
    a table checks them with `emma.arm.clearance.is_legal`.
    """
    result = points_and_clearance(model, expand10(q10))
    arm = model.arm
    tcp = result.points[:, -1, :]
    distance = np.linalg.norm(tcp - targets, axis=-1)
    soft, hard = profile_terms(model, profile, q10, result.points)
    hard = (
        hard
        + np.maximum(arm.tank_clearance_ft - result.tank_ft, 0.0)
        + np.maximum(arm.self_clearance_ft - result.self_ft, 0.0)
    )
    hard_ok = hard <= 0.0
    fitness = distance + soft + np.where(hard_ok, 0.0, HARD_OFFSET_FT + HARD_SLOPE_FT * hard)
    return Evaluation(fitness, distance, hard_ok, soft, result.tank_ft, result.self_ft, tcp)
