"""The robot and tank model: frozen configuration with the SPEC's defaults, and its hash.

Core units are feet and radians. The 20 joint angles follow SPEC section 3 order; the 11
independent joints drive them through the stage coupling (`expand`, `reduce`).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import numpy as np

from emma.errors import ConfigurationError, CouplingError, JointLimitError

if TYPE_CHECKING:
    from emma.clearance import Clearance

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


Vector3 = tuple[float, float, float]


def _vector3(value: object, name: str) -> Vector3:
    try:
        x, y, z = (float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be three numbers (x, y, z) in feet") from None
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise ConfigurationError(f"{name} must be finite numbers")
    return (x, y, z)


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder with flat ends between two points on its axis (feet): a pipe, a
    riser, a thermocouple tree. Any axis: vertical, horizontal or slanted."""

    name: str
    start_ft: Vector3
    end_ft: Vector3
    radius_ft: float
    kind: Literal["cylinder"] = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_ft", _vector3(self.start_ft, f"{self.name}: start_ft"))
        object.__setattr__(self, "end_ft", _vector3(self.end_ft, f"{self.name}: end_ft"))
        if not (math.isfinite(self.radius_ft) and self.radius_ft > 0):
            raise ConfigurationError(f"{self.name}: radius_ft must be a positive number")
        if self.length_ft < 1e-6:
            raise ConfigurationError(f"{self.name}: start_ft and end_ft must differ (its axis)")

    @property
    def length_ft(self) -> float:
        return math.dist(self.start_ft, self.end_ft)

    @property
    def center_ft(self) -> Vector3:
        a, b = self.start_ft, self.end_ft
        return ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2)

    @property
    def bounding_radius_ft(self) -> float:
        """Radius of the smallest sphere round the centre that holds the whole cylinder."""
        return math.hypot(self.length_ft / 2, self.radius_ft)

    def moved(self, offset_ft: Vector3) -> Cylinder:
        """The same cylinder shifted by `offset_ft`."""
        a, b, d = self.start_ft, self.end_ft, offset_ft
        return replace(
            self,
            start_ft=(a[0] + d[0], a[1] + d[1], a[2] + d[2]),
            end_ft=(b[0] + d[0], b[1] + d[1], b[2] + d[2]),
        )


@dataclass(frozen=True)
class Box:
    """A solid box (feet): centre, sizes along its own axes, turned by `yaw_deg` about z."""

    name: str
    center_ft: Vector3
    size_ft: Vector3
    yaw_deg: float = 0.0
    kind: Literal["box"] = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_ft", _vector3(self.center_ft, f"{self.name}: center_ft"))
        object.__setattr__(self, "size_ft", _vector3(self.size_ft, f"{self.name}: size_ft"))
        if min(self.size_ft) <= 0:
            raise ConfigurationError(f"{self.name}: size_ft must be three positive numbers")
        if not math.isfinite(self.yaw_deg):
            raise ConfigurationError(f"{self.name}: yaw_deg must be a finite number")

    @property
    def bounding_radius_ft(self) -> float:
        return math.hypot(*self.size_ft) / 2

    def moved(self, offset_ft: Vector3) -> Box:
        c, d = self.center_ft, offset_ft
        return replace(self, center_ft=(c[0] + d[0], c[1] + d[1], c[2] + d[2]))


Obstacle = Box | Cylinder


@dataclass(frozen=True, eq=False)
class WasteSurface:
    """The top of the waste as a height map: heights (feet above the floor) at the nodes of
    a regular grid, `heights_ft[j, i]` at x = x0 + i·spacing, y = y0 + j·spacing; linear on
    the two triangles of each cell (split along the diagonal from (i, j) to (i+1, j+1)).
    The grid covers the tank's floor; the waste is everything below the surface."""

    origin_ft: tuple[float, float]
    spacing_ft: float
    heights_ft: np.ndarray
    source: str = "grid"

    def __post_init__(self) -> None:
        heights = np.array(self.heights_ft, dtype=np.float64)
        if heights.ndim != 2 or min(heights.shape) < 2:
            raise ConfigurationError(
                f"waste heights must be a 2-D grid of at least 2 x 2 values; got shape "
                f"{heights.shape}"
            )
        if not np.isfinite(heights).all():
            raise ConfigurationError("waste heights must be finite numbers")
        if heights.min() < 0:
            raise ConfigurationError(
                f"waste heights must be >= 0 ft (the floor); the lowest is {heights.min():.3f}"
            )
        if not (math.isfinite(self.spacing_ft) and self.spacing_ft > 0):
            raise ConfigurationError("waste spacing_ft must be a positive number")
        heights.flags.writeable = False
        object.__setattr__(self, "heights_ft", heights)
        object.__setattr__(self, "origin_ft", (float(self.origin_ft[0]), float(self.origin_ft[1])))

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx) nodes."""
        return (int(self.heights_ft.shape[0]), int(self.heights_ft.shape[1]))

    @property
    def extent_ft(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the grid."""
        x0, y0 = self.origin_ft
        ny, nx = self.shape
        return (x0, x0 + (nx - 1) * self.spacing_ft, y0, y0 + (ny - 1) * self.spacing_ft)

    @cached_property
    def digest(self) -> str:
        """SHA-256 of the grid (origin, spacing, shape, heights as float64 bytes)."""
        digest = hashlib.sha256()
        digest.update(json.dumps(
            [float.hex(self.origin_ft[0]), float.hex(self.origin_ft[1]),
             float.hex(self.spacing_ft), list(self.shape)]
        ).encode())  # fmt: skip
        digest.update(np.ascontiguousarray(self.heights_ft, dtype="<f8").tobytes())
        return digest.hexdigest()

    def describe(self) -> dict[str, object]:
        """The surface as plain data for metadata and the API (the heights by digest)."""
        return {
            "origin_ft": list(self.origin_ft),
            "spacing_ft": self.spacing_ft,
            "shape": list(self.shape),
            "min_ft": float(self.heights_ft.min()),
            "max_ft": float(self.heights_ft.max()),
            "source": self.source,
            "sha256": self.digest,
        }

    def height_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Surface height (feet) under points (x, y); 0 (the floor) off the grid."""
        x0, y0 = self.origin_ft
        ny, nx = self.shape
        u = (np.asarray(x, dtype=np.float64) - x0) / self.spacing_ft
        v = (np.asarray(y, dtype=np.float64) - y0) / self.spacing_ft
        inside = (u >= 0) & (u <= nx - 1) & (v >= 0) & (v <= ny - 1)
        i = np.clip(np.floor(u), 0, nx - 2).astype(np.intp)
        j = np.clip(np.floor(v), 0, ny - 2).astype(np.intp)
        fu = np.clip(u - i, 0.0, 1.0)
        fv = np.clip(v - j, 0.0, 1.0)
        h = self.heights_ft
        h00, h10, h01, h11 = h[j, i], h[j, i + 1], h[j + 1, i], h[j + 1, i + 1]
        lower = fu >= fv  # the triangle (i,j), (i+1,j), (i+1,j+1)
        z = np.where(
            lower,
            h00 + fu * (h10 - h00) + fv * (h11 - h10),
            h00 + fv * (h01 - h00) + fu * (h11 - h01),
        )
        return np.where(inside, z, 0.0)


def contents_hash(obstacles: tuple[Obstacle, ...], waste: WasteSurface | None) -> str:
    """SHA-256 of a tank's contents: every object's fields and the waste grid's digest."""
    data = {
        "objects": [asdict(o) for o in obstacles],
        "waste": None if waste is None else waste.digest,
    }
    text = json.dumps(_canonical(data), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class TankConfig:
    """The tank: a vertical cylinder with a spherical-cap dome and a riser (feet).

    World frame: origin at the centre of the floor, z up, riser on the z axis.
    """

    radius_ft: float = 37.5
    wall_height_ft: float = 30.0
    dome_apex_ft: float = 39.0
    riser_radius_ft: float = 1.0
    riser_top_ft: float = 42.0
    obstacles: tuple[Obstacle, ...] = ()
    waste: WasteSurface | None = None

    def __post_init__(self) -> None:
        if not (self.radius_ft > 0 and self.wall_height_ft > 0):
            raise ConfigurationError("tank radius and wall height must be positive")
        if not self.dome_apex_ft > self.wall_height_ft:
            raise ConfigurationError("the dome apex must be above the wall top")
        if not 0 < self.riser_radius_ft < self.radius_ft:
            raise ConfigurationError("the riser radius must be positive and below the tank's")
        if not self.riser_top_ft > self.dome_apex_ft:
            raise ConfigurationError("the riser top must be above the dome apex")
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            twice = sorted({n for n in names if names.count(n) > 1})
            raise ConfigurationError(f"object names must be unique; repeated: {twice}")
        if self.waste is not None and float(self.waste.heights_ft.max()) >= self.wall_height_ft:
            raise ConfigurationError(
                f"the waste surface must stay below the wall top ({self.wall_height_ft} ft); "
                f"its highest point is {float(self.waste.heights_ft.max()):.2f} ft"
            )

    @property
    def is_empty(self) -> bool:
        """True for a tank with no objects and no waste surface (it is axisymmetric)."""
        return not self.obstacles and self.waste is None

    @cached_property
    def contents_hash(self) -> str:
        """SHA-256 of the contents' geometry (every object's fields, the waste grid's
        digest): the world hash a table records (`emma.world.World.hash` is the same)."""
        return contents_hash(self.obstacles, self.waste)

    def to_dict(self) -> dict[str, object]:
        """Plain data (feet); the waste surface by its description and digest. An empty
        tank's data is what it was before the world model existed, so its hash is too."""
        data: dict[str, object] = {
            "radius_ft": self.radius_ft,
            "wall_height_ft": self.wall_height_ft,
            "dome_apex_ft": self.dome_apex_ft,
            "riser_radius_ft": self.riser_radius_ft,
            "riser_top_ft": self.riser_top_ft,
            "obstacles": [asdict(o) for o in self.obstacles],
        }
        if self.waste is not None:
            data["waste"] = self.waste.describe()
        return data

    @property
    def dome_center_z_ft(self) -> float:
        """z of the centre of the dome's sphere (on the axis, below the floor by default)."""
        rise = self.dome_apex_ft - self.wall_height_ft
        return self.wall_height_ft - (self.radius_ft**2 - rise**2) / (2.0 * rise)

    @property
    def dome_radius_ft(self) -> float:
        """Radius of the dome's sphere."""
        return self.dome_apex_ft - self.dome_center_z_ft


def _canonical(value: object) -> object:
    """Turn a configuration into JSON-safe data whose text is the same on every machine."""
    if isinstance(value, float):
        return float.hex(value)
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    return value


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
        from emma.validate import as_angles

        q11 = as_angles(q11, (N_INDEPENDENT, N_POSITIONING), "q11")
        if q11.shape[-1] == N_POSITIONING:
            q11 = np.concatenate([q11, np.zeros((*q11.shape[:-1], 1))], axis=-1)
        return q11[..., list(INDEPENDENT_OF_JOINT)]

    def reduce(self, q: np.ndarray, *, atol: float = 1e-9) -> np.ndarray:
        """20 joint angles `(..., 20)` -> 11 independent joints, checking the coupling.

        Raises `CouplingError` if coupled joints differ by more than `atol` (rad).
        """
        from emma.validate import as_angles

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
        from emma.validate import as_angles

        q = as_angles(q, (N_JOINTS,), "q")
        return np.all((q >= self.lower - atol) & (q <= self.upper + atol), axis=-1)

    def require_within_limits(self, q: np.ndarray, *, atol: float = 1e-12) -> None:
        """Raise `JointLimitError` naming the first joint outside its limits."""
        from emma.validate import as_angles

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
        from emma.kinematics import chain_points

        return chain_points(self.arm, q)

    def tcp(self, q: np.ndarray) -> np.ndarray:
        """The TCP (gripper tip) `(..., 3)` in feet for `q` `(..., 20)` in radians."""
        from emma.kinematics import tcp

        return tcp(self.arm, q)

    def link_frames(self, q: np.ndarray) -> np.ndarray:
        """Pose of each link `(..., 12, 4, 4)`: origin at its start, local z along it."""
        from emma.kinematics import link_frames

        return link_frames(self.arm, q)

    def tcp_frame(self, q: np.ndarray) -> np.ndarray:
        """`T_world_tcp` `(..., 4, 4)`: the gripper's orientation at the TCP."""
        from emma.kinematics import tcp_frame

        return tcp_frame(self.arm, q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """d TCP / d (10 positioning joints) `(..., 3, 10)` in ft/rad, couplings summed."""
        from emma.kinematics import jacobian

        return jacobian(self.arm, q)

    # ---------------------------------------------------------------- clearance

    def clearance(self, q: np.ndarray) -> Clearance:
        """Smallest tank and self clearance (feet) of `q` `(..., 20)` and where they are."""
        from emma.clearance import clearance

        return clearance(self, q)

    def is_legal(self, q: np.ndarray) -> np.ndarray:
        """SPEC section 3 legality per configuration: limits, tank and self clearance."""
        from emma.clearance import is_legal

        return is_legal(self, q)

    def require_legal(self, q: np.ndarray) -> None:
        """Raise `JointLimitError` or `ClearanceError` saying why `q` is not legal."""
        from emma.clearance import require_legal

        require_legal(self, q)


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
