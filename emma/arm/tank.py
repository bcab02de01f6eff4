"""The tank: its shell (a cylinder, a dome, the riser) and its contents (objects and the
waste surface), in feet, world frame.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, replace
from functools import cached_property
from typing import Literal

import numpy as np

from emma.arm.spec import _canonical
from emma.errors import ConfigurationError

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
        digest): the world hash a table records (`emma.world.file.World.hash` is the same)."""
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
