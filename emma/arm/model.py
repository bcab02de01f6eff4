"""The model: the arm (`emma.arm.spec`) in its tank (`emma.arm.tank`), frozen, with its hash.

Core units are feet and radians. The 20 joint angles follow SPEC section 3 order; the 11
independent joints drive them through the stage coupling (`expand`, `reduce`). Kinematics
and clearance are methods for convenience: they call down into `emma.arm.kinematics` and
`emma.arm.clearance`, which do not import this module.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from functools import cached_property

import numpy as np

from emma.arm import clearance as _clearance
from emma.arm import kinematics as _kinematics
from emma.arm.clearance import Clearance
from emma.arm.spec import (
    FIRST_JOINT_OF_INDEPENDENT,
    INDEPENDENT_OF_JOINT,
    JOINT_NAMES,
    N_INDEPENDENT,
    N_JOINTS,
    N_POSITIONING,
    ArmConfig,
    _canonical,
)
from emma.arm.tank import TankConfig
from emma.errors import ConfigurationError, CouplingError, JointLimitError
from emma.validate import as_angles


@dataclass(frozen=True)
class Model:
    """The whole model: arm and tank. Pure kinematics and clearance are methods of it.

    Arrays of angles are radians with the batch shape leading: `q` is `(..., 20)`.
    """

    arm: ArmConfig = field(default_factory=ArmConfig)
    tank: TankConfig = field(default_factory=TankConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.arm, ArmConfig) or not isinstance(self.tank, TankConfig):
            raise ConfigurationError("a Model is built from an ArmConfig and a TankConfig")
        if not self.arm.z_top_ft > self.tank.dome_apex_ft:
            raise ConfigurationError(
                f"the arm's top (z_top_ft = {self.arm.z_top_ft} ft) must be above the dome apex "
                f"({self.tank.dome_apex_ft} ft): the actuation package sits on the riser"
            )
        if not self.arm.link_radii_ft[0] < self.tank.riser_radius_ft:
            raise ConfigurationError(
                f"the mast (radius {self.arm.link_radii_ft[0]} ft) must fit in the riser "
                f"(radius {self.tank.riser_radius_ft} ft)"
            )

    # ---------------------------------------------------------------- identity

    def to_dict(self) -> dict[str, object]:
        """The configuration as plain data (feet, radians), for metadata and the API."""
        return {"arm": asdict(self.arm), "tank": self.tank.to_dict()}

    @cached_property
    def hash(self) -> str:
        """A stable SHA-256 of the whole configuration (exact floats, field names)."""
        text = json.dumps(_canonical(self.to_dict()), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    # ---------------------------------------------------------------- joints

    @cached_property
    def lower(self) -> np.ndarray:
        """Lower limits of the 20 joints (rad), read-only."""
        return _frozen([j.lower for j in self.arm.joints])

    @cached_property
    def upper(self) -> np.ndarray:
        """Upper limits of the 20 joints (rad), read-only."""
        return _frozen([j.upper for j in self.arm.joints])

    @cached_property
    def velocity_limits(self) -> np.ndarray:
        """Velocity limits of the 20 joints (rad/s), read-only."""
        return _frozen([j.velocity for j in self.arm.joints])

    @cached_property
    def acceleration_limits(self) -> np.ndarray:
        """Acceleration limits of the 20 joints (rad/s²), read-only."""
        return _frozen([j.acceleration for j in self.arm.joints])

    @cached_property
    def independent_lower(self) -> np.ndarray:
        """Lower limits of the 11 independent joints (rad)."""
        return _frozen(self.lower[list(FIRST_JOINT_OF_INDEPENDENT)])

    @cached_property
    def independent_upper(self) -> np.ndarray:
        """Upper limits of the 11 independent joints (rad)."""
        return _frozen(self.upper[list(FIRST_JOINT_OF_INDEPENDENT)])

    @cached_property
    def independent_velocity_limits(self) -> np.ndarray:
        """Velocity limits of the 11 independent joints (rad/s)."""
        return _frozen(self.velocity_limits[list(FIRST_JOINT_OF_INDEPENDENT)])

    @cached_property
    def independent_acceleration_limits(self) -> np.ndarray:
        """Acceleration limits of the 11 independent joints (rad/s²)."""
        return _frozen(self.acceleration_limits[list(FIRST_JOINT_OF_INDEPENDENT)])

    @cached_property
    def coupling_matrix(self) -> np.ndarray:
        """E with `q20 = q11 @ E.T`: shape (20, 11), ones where a joint follows an input."""
        E = np.zeros((N_JOINTS, N_INDEPENDENT))
        E[np.arange(N_JOINTS), list(INDEPENDENT_OF_JOINT)] = 1.0
        E.flags.writeable = False
        return E

    def expand(self, q11: np.ndarray) -> np.ndarray:
        """11 independent joints `(..., 11)` -> 20 joint angles `(..., 20)` (radians).

        A `(..., 10)` input (the positioning joints) is accepted and the gripper set to 0.
        """
        q11 = as_angles(q11, (N_INDEPENDENT, N_POSITIONING), "q11")
        if q11.shape[-1] == N_POSITIONING:
            q11 = np.concatenate([q11, np.zeros((*q11.shape[:-1], 1))], axis=-1)
        return q11[..., list(INDEPENDENT_OF_JOINT)]

    def reduce(self, q: np.ndarray, *, atol: float = 1e-9) -> np.ndarray:
        """20 joint angles `(..., 20)` -> 11 independent joints, checking the coupling.

        Raises `CouplingError` if coupled joints differ by more than `atol` (rad).
        """
        q = as_angles(q, (N_JOINTS,), "q")
        q11 = q[..., list(FIRST_JOINT_OF_INDEPENDENT)]
        deviation = np.abs(q - q11[..., list(INDEPENDENT_OF_JOINT)])
        if deviation.size and deviation.max() > atol:
            flat = deviation.reshape(-1, N_JOINTS).max(axis=0)
            j = int(np.argmax(flat))
            lead = JOINT_NAMES[FIRST_JOINT_OF_INDEPENDENT[INDEPENDENT_OF_JOINT[j]]]
            raise CouplingError(
                f"joint {JOINT_NAMES[j]} differs from its coupled joint {lead} by "
                f"{math.degrees(flat[j]):.6g} deg; coupled joints must be equal "
                f"(within {math.degrees(atol):.2g} deg)"
            )
        return q11

    def within_limits(self, q: np.ndarray, *, atol: float = 1e-12) -> np.ndarray:
        """Per configuration: every joint within its limits (bool, shape `(...)`)."""
        q = as_angles(q, (N_JOINTS,), "q")
        return np.all((q >= self.lower - atol) & (q <= self.upper + atol), axis=-1)

    def require_within_limits(self, q: np.ndarray, *, atol: float = 1e-12) -> None:
        """Raise `JointLimitError` naming the first joint outside its limits."""
        q = as_angles(q, (N_JOINTS,), "q")
        bad = (q < self.lower - atol) | (q > self.upper + atol)
        if bad.any():
            flat_q = q.reshape(-1, N_JOINTS)
            row, j = np.argwhere(bad.reshape(-1, N_JOINTS))[0]
            spec = self.arm.joints[j]
            raise JointLimitError(
                f"joint {spec.name} is at {math.degrees(flat_q[row, j]):.4f} deg; allowed "
                f"{math.degrees(spec.lower):.4f} .. {math.degrees(spec.upper):.4f} deg"
            )

    # ---------------------------------------------------------------- kinematics

    def chain_points(self, q: np.ndarray) -> np.ndarray:
        """The 13 chain points `(..., 13, 3)` in feet for `q` `(..., 20)` in radians."""
        return _kinematics.chain_points(self.arm, q)

    def tcp(self, q: np.ndarray) -> np.ndarray:
        """The TCP (gripper tip) `(..., 3)` in feet for `q` `(..., 20)` in radians."""
        return _kinematics.tcp(self.arm, q)

    def link_frames(self, q: np.ndarray) -> np.ndarray:
        """Pose of each link `(..., 12, 4, 4)`: origin at its start, local z along it."""
        return _kinematics.link_frames(self.arm, q)

    def tcp_frame(self, q: np.ndarray) -> np.ndarray:
        """`T_world_tcp` `(..., 4, 4)`: the gripper's orientation at the TCP."""
        return _kinematics.tcp_frame(self.arm, q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """d TCP / d (10 positioning joints) `(..., 3, 10)` in ft/rad, couplings summed."""
        return _kinematics.jacobian(self.arm, q)

    # ---------------------------------------------------------------- clearance

    def clearance(self, q: np.ndarray) -> Clearance:
        """Smallest tank and self clearance (feet) of `q` `(..., 20)` and where they are."""
        return _clearance.clearance(self, q)

    def is_legal(self, q: np.ndarray) -> np.ndarray:
        """SPEC section 3 legality per configuration: limits, tank and self clearance."""
        return _clearance.is_legal(self, q)

    def require_legal(self, q: np.ndarray) -> None:
        """Raise `JointLimitError` or `ClearanceError` saying why `q` is not legal."""
        _clearance.require_legal(self, q)


def _frozen(values: object) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


_DEFAULT: Model | None = None


def default_model() -> Model:
    """The default EMMA model of the SPEC (shared instance; it is immutable)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = Model()
    return _DEFAULT
