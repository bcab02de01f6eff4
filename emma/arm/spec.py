"""The arm's specification: its joints and their names, coupling and limits, its links
(SPEC section 3). Feet and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from emma.errors import ConfigurationError

JOINT_NAMES: tuple[str, ...] = (
    "mast_roll",
    "stage1_pitch",
    "stage2_pitch",
    "stage3_pitch",
    "s4c1_pitch",
    "s4c1_yaw",
    "s4c2_pitch",
    "s4c2_yaw",
    "s4c3_pitch",
    "s4c3_yaw",
    "s5c1_pitch",
    "s5c1_yaw",
    "s5c2_pitch",
    "s5c2_yaw",
    "s5c3_pitch",
    "s5c3_yaw",
    "wrist_roll",
    "wrist_pitch",
    "jaw_left",
    "jaw_right",
)
"""The 20 joint angles, in the order used everywhere (tables, API, URDF)."""

INDEPENDENT_JOINT_NAMES: tuple[str, ...] = (
    "mast_roll",
    "stage1_pitch",
    "stage2_pitch",
    "stage3_pitch",
    "stage4_pitch",
    "stage4_yaw",
    "stage5_pitch",
    "stage5_yaw",
    "wrist_roll",
    "wrist_pitch",
    "gripper",
)
"""The 11 independent joints; the first 10 position the TCP."""

INDEPENDENT_OF_JOINT: tuple[int, ...] = (
    0,
    1,
    2,
    3,
    4,
    5,
    4,
    5,
    4,
    5,
    6,
    7,
    6,
    7,
    6,
    7,
    8,
    9,
    10,
    10,
)
"""For each of the 20 joints, the index of the independent joint that drives it."""

N_JOINTS = 20
N_INDEPENDENT = 11
N_POSITIONING = 10
N_POINTS = 13
N_LINKS = 12

LINK_NAMES: tuple[str, ...] = (
    "mast",
    "stage1",
    "stage2",
    "stage3",
    "stage4_seg1",
    "stage4_seg2",
    "stage4_seg3",
    "stage5_seg1",
    "stage5_seg2",
    "stage5_seg3",
    "wrist",
    "gripper",
)
"""Link k runs from chain point k to chain point k + 1."""

CHAIN_POINT_NAMES: tuple[str, ...] = (
    "actuation_package",
    "mast_end",
    "stage1_end",
    "stage2_end",
    "stage3_end",
    "stage4_seg1_end",
    "stage4_seg2_end",
    "stage4_seg3_end",
    "stage5_seg1_end",
    "stage5_seg2_end",
    "stage5_seg3_end",
    "wrist_end",
    "tcp",
)
"""The 13 chain points, in the order of `chain_points` (and of `fk_vectors.json`)."""

# Independent joint -> the first of the 20 joints it drives (used to read limits and reduce).
FIRST_JOINT_OF_INDEPENDENT: tuple[int, ...] = tuple(
    INDEPENDENT_OF_JOINT.index(i) for i in range(N_INDEPENDENT)
)


@dataclass(frozen=True)
class JointSpec:
    """Limits of one joint, in radians, rad/s and rad/s²."""

    name: str
    lower: float
    upper: float
    velocity: float
    acceleration: float

    def __post_init__(self) -> None:
        values = (self.lower, self.upper, self.velocity, self.acceleration)
        if not all(math.isfinite(v) for v in values):
            raise ConfigurationError(f"joint {self.name}: limits must be finite numbers")
        if not self.lower < self.upper:
            raise ConfigurationError(
                f"joint {self.name}: lower limit {math.degrees(self.lower):.3f} deg must be "
                f"below upper limit {math.degrees(self.upper):.3f} deg"
            )
        if self.velocity <= 0 or self.acceleration <= 0:
            raise ConfigurationError(
                f"joint {self.name}: velocity and acceleration limits must be positive"
            )

    @classmethod
    def from_degrees(
        cls, name: str, lower_deg: float, upper_deg: float, v_deg_s: float, a_deg_s2: float
    ) -> JointSpec:
        return cls(
            name,
            math.radians(lower_deg),
            math.radians(upper_deg),
            math.radians(v_deg_s),
            math.radians(a_deg_s2),
        )


def _default_joints() -> tuple[JointSpec, ...]:
    # name -> (lower, upper, v max, a max) in degrees, SPEC section 3.
    table_deg = {
        "mast_roll": (-180, 180, 10, 20),
        "stage_pitch": (0, 45, 4, 8),
        "s4_pitch": (-30, 30, 8, 16),
        "s4_yaw": (-15, 15, 8, 16),
        "s5": (-30, 30, 10, 20),
        "wrist_roll": (-180, 180, 30, 60),
        "wrist_pitch": (-60, 60, 20, 40),
        "jaw": (0, 30, 30, 60),
    }
    kinds = (
        ["mast_roll"]
        + ["stage_pitch"] * 3
        + ["s4_pitch", "s4_yaw"] * 3
        + ["s5", "s5"] * 3
        + ["wrist_roll", "wrist_pitch", "jaw", "jaw"]
    )
    return tuple(
        JointSpec.from_degrees(name, *table_deg[kind])
        for name, kind in zip(JOINT_NAMES, kinds, strict=True)
    )


@dataclass(frozen=True)
class ArmConfig:
    """Geometry and limits of the arm (feet, radians). Defaults are SPEC section 3."""

    z_top_ft: float = 42.0
    mast_length_ft: float = 13.0
    stage_lengths_ft: tuple[float, float, float] = (11.0, 11.0, 11.0)
    stage4_segment_length_ft: float = 2.5
    stage5_segment_length_ft: float = 1.5
    wrist_length_ft: float = 1.0
    gripper_length_ft: float = 1.0
    link_radii_ft: tuple[float, ...] = (
        0.5,
        0.5,
        0.5,
        0.5,
        0.35,
        0.35,
        0.35,
        0.3,
        0.3,
        0.3,
        0.25,
        0.2,
    )
    tank_clearance_ft: float = 0.25
    self_clearance_ft: float = 0.1
    joints: tuple[JointSpec, ...] = field(default_factory=_default_joints)

    def __post_init__(self) -> None:
        if len(self.stage_lengths_ft) != 3:
            raise ConfigurationError("stage_lengths_ft must hold 3 lengths (stages 1-3)")
        if len(self.link_radii_ft) != N_LINKS:
            raise ConfigurationError(f"link_radii_ft must hold {N_LINKS} radii, one per link")
        if len(self.joints) != N_JOINTS:
            raise ConfigurationError(f"joints must hold {N_JOINTS} JointSpec, in SPEC order")
        if tuple(j.name for j in self.joints) != JOINT_NAMES:
            raise ConfigurationError(f"joint names must be, in order: {', '.join(JOINT_NAMES)}")
        positive = (*self.link_lengths_ft, *self.link_radii_ft, self.z_top_ft)
        if not all(math.isfinite(v) and v > 0 for v in positive):
            raise ConfigurationError("link lengths, radii and z_top_ft must be positive and finite")
        if self.tank_clearance_ft < 0 or self.self_clearance_ft < 0:
            raise ConfigurationError("clearances must be >= 0 ft")
        for i, first in enumerate(FIRST_JOINT_OF_INDEPENDENT):
            ref = self.joints[first]
            for j, group in enumerate(INDEPENDENT_OF_JOINT):
                other = self.joints[j]
                same = (ref.lower, ref.upper, ref.velocity, ref.acceleration) == (
                    other.lower,
                    other.upper,
                    other.velocity,
                    other.acceleration,
                )
                if group == i and not same:
                    raise ConfigurationError(
                        f"coupled joints {ref.name} and {other.name} must share their limits"
                    )

    @property
    def link_lengths_ft(self) -> tuple[float, ...]:
        """Length of each of the 12 links, mast first, gripper last."""
        return (
            self.mast_length_ft,
            *self.stage_lengths_ft,
            *(self.stage4_segment_length_ft,) * 3,
            *(self.stage5_segment_length_ft,) * 3,
            self.wrist_length_ft,
            self.gripper_length_ft,
        )


def _canonical(value: object) -> object:
    """Turn a configuration into JSON-safe data whose text is the same on every machine."""
    if isinstance(value, float):
        return float.hex(value)
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    return value
