"""Workspace grids: the nodes an IK table is trained on, their neighbours and colours.

Two kinds of grid (feet):

- ``"plane"``: nodes in the half-plane of mast angle 0 (world y = 0), axes ``(x, z)`` with
  x the radial distance from the tank axis. The mast rotation carries the plane round the
  tank, so a plane table serves every azimuth of a rotationally symmetric tank.
- ``"volume"``: nodes in the world, axes ``(x, y, z)``, for tanks whose obstacles break the
  symmetry.

Nodes are indexed ``ij`` (the first axis varies slowest), flat indices are C order. A node
outside ``inside`` is not a target at all (outside the tank, or too close to its wall for
the gripper); it has no neighbours.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from emma.errors import ConfigurationError, ShapeError
from emma.arm.clearance import _point_tank_distance, contents_distance
from emma.validate import as_array
from emma.validate import as_points

if TYPE_CHECKING:
    from emma.arm.model import Model

GridKind = Literal["plane", "volume"]
KINDS: tuple[GridKind, ...] = ("plane", "volume")
AXIS_NAMES: dict[str, tuple[str, ...]] = {"plane": ("x", "z"), "volume": ("x", "y", "z")}

MAX_NODES = 200_000
"""Largest grid accepted (memory and training time grow with it)."""


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class Grid:
    """A rectilinear grid of IK targets (feet).

    kind: "plane" (axes x, z in the mast-angle-0 plane) or "volume" (axes x, y, z, world).
    axes: one strictly increasing 1-D array of node coordinates per axis (ft).
    inside: `shape` bool, True where the node is a target (inside the tank with clearance).
    name: a short label for metadata and plots.
    """

    kind: GridKind
    axes: tuple[np.ndarray, ...]
    inside: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigurationError(
                f"grid kind must be one of {', '.join(KINDS)}; got {self.kind!r}"
            )
        n_axes = len(AXIS_NAMES[self.kind])
        if len(self.axes) != n_axes:
            raise ConfigurationError(
                f"a {self.kind} grid has {n_axes} axes ({', '.join(AXIS_NAMES[self.kind])}); "
                f"got {len(self.axes)}"
            )
        axes = []
        for name, values in zip(AXIS_NAMES[self.kind], self.axes, strict=True):
            axis = np.array(values, dtype=np.float64).reshape(-1)
            if axis.size < 1 or not np.isfinite(axis).all():
                raise ConfigurationError(f"grid axis {name} must hold at least one finite value")
            if axis.size > 1 and not (np.diff(axis) > 0).all():
                raise ConfigurationError(f"grid axis {name} must be strictly increasing")
            axes.append(_readonly(axis))
        shape = _checked_shape(*axes)
        inside = np.array(self.inside, dtype=bool)
        if inside.shape != shape:
            raise ShapeError(f"grid inside mask must have shape {shape}; got {inside.shape}")
        object.__setattr__(self, "axes", tuple(axes))
        object.__setattr__(self, "inside", _readonly(inside))

    # ------------------------------------------------------------------ shape

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of nodes along each axis."""
        return tuple(a.size for a in self.axes)

    @property
    def ndim(self) -> int:
        """2 for a plane grid, 3 for a volume grid."""
        return len(self.axes)

    @property
    def size(self) -> int:
        """Number of nodes, inside or not."""
        return math.prod(self.shape)

    @property
    def n_inside(self) -> int:
        """Number of nodes that are targets."""
        return int(self.inside.sum())

    @property
    def axis_names(self) -> tuple[str, ...]:
        """("x", "z") for a plane grid, ("x", "y", "z") for a volume grid."""
        return AXIS_NAMES[self.kind]

    @property
    def spacing_ft(self) -> tuple[float, ...]:
        """Node spacing along each axis (ft): the mean step; 0 for a one-node axis."""
        return tuple(float(np.diff(a).mean()) if a.size > 1 else 0.0 for a in self.axes)

    # ------------------------------------------------------------------ coordinates

    @cached_property
    def coordinates(self) -> np.ndarray:
        """Grid coordinates of every node `shape + (ndim,)` (ft): (x, z) or (x, y, z)."""
        mesh = np.meshgrid(*self.axes, indexing="ij")
        return _readonly(np.stack(mesh, axis=-1))

    @cached_property
    def nodes(self) -> np.ndarray:
        """Node positions `shape + (3,)` (ft) in the table's frame.

        A plane grid's nodes lie in the mast-angle-0 plane: (x, 0, z). A volume grid's are
        world points.
        """
        c = self.coordinates
        if self.kind == "plane":
            nodes = np.stack([c[..., 0], np.zeros(self.shape), c[..., 1]], axis=-1)
        else:
            nodes = c.copy()
        return _readonly(nodes)

    def frame_coordinates(self, points: np.ndarray) -> np.ndarray:
        """World points `(..., 3)` -> this grid's coordinates `(..., ndim)` (ft).

        A plane grid maps a point to (hypot(x, y), z); its azimuth is the mast angle.
        """
        p = as_points(points)
        if self.kind == "plane":
            return np.stack([np.hypot(p[..., 0], p[..., 1]), p[..., 2]], axis=-1)
        return p.copy()

    def fractional_index(self, coordinates: np.ndarray) -> np.ndarray:
        """Grid coordinates `(..., ndim)` (ft) -> fractional node indices `(..., ndim)`.

        Linear between nodes and extrapolated linearly beyond the first and last node, so
        a result outside [0, n - 1] on an axis means outside the grid.
        """
        c = as_array(coordinates, (self.ndim,), "coordinates")
        out = np.empty_like(c)
        for k, axis in enumerate(self.axes):
            if axis.size == 1:
                out[..., k] = c[..., k] - axis[0]
                continue
            index = np.interp(c[..., k], axis, np.arange(axis.size, dtype=np.float64))
            below = c[..., k] < axis[0]
            above = c[..., k] > axis[-1]
            out[..., k] = np.where(below, (c[..., k] - axis[0]) / (axis[1] - axis[0]), index)
            out[..., k] = np.where(
                above, axis.size - 1 + (c[..., k] - axis[-1]) / (axis[-1] - axis[-2]), out[..., k]
            )
        return out

    # ------------------------------------------------------------------ neighbours

    @cached_property
    def _pairs_by_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """Neighbouring inside node pairs `(M, 2)` (flat, first < second) and their axis `(M,)`."""
        index = np.arange(self.size).reshape(self.shape)
        pairs, along = [], []
        for k in range(self.ndim):
            lo = [slice(None)] * self.ndim
            hi = [slice(None)] * self.ndim
            lo[k] = slice(0, -1)
            hi[k] = slice(1, None)
            both = self.inside[tuple(lo)] & self.inside[tuple(hi)]
            pairs.append(np.stack([index[tuple(lo)][both], index[tuple(hi)][both]], axis=-1))
            along.append(np.full(int(both.sum()), k))
        stacked = np.concatenate(pairs, axis=0).astype(np.int64).reshape(-1, 2)
        axis = np.concatenate(along).astype(np.int64)
        order = np.lexsort((stacked[:, 1], stacked[:, 0]))
        return stacked[order], axis[order]

    @cached_property
    def neighbour_pairs(self) -> np.ndarray:
        """Pairs of neighbouring inside nodes `(M, 2)`, flat indices, first < second.

        Neighbours differ by one step along one axis: 4 per node in a plane, 6 in a volume.
        """
        return _readonly(self._pairs_by_axis[0].copy())

    @cached_property
    def neighbour_table(self) -> np.ndarray:
        """Neighbours of every node `(size, 2 * ndim)`, flat indices, -1 where there is none.

        Column 2k is the step -1 along axis k, column 2k + 1 the step +1. Nodes outside
        `inside` have no neighbours and are nobody's neighbour.
        """
        table = np.full((self.size, 2 * self.ndim), -1, dtype=np.int64)
        pairs, axis = self._pairs_by_axis
        # The pair (a, b) along axis k: b is a's +1 neighbour, a is b's -1 neighbour.
        table[pairs[:, 0], 2 * axis + 1] = pairs[:, 1]
        table[pairs[:, 1], 2 * axis] = pairs[:, 0]
        return _readonly(table)

    @cached_property
    def colour(self) -> np.ndarray:
        """Checkerboard colour of every node `shape` (int 0 or 1): neighbours differ."""
        mesh = np.meshgrid(*(np.arange(n) for n in self.shape), indexing="ij")
        return _readonly((np.sum(mesh, axis=0) % 2).astype(np.int8))

    # ------------------------------------------------------------------ description

    def describe(self) -> dict[str, Any]:
        """Plain data about the grid for metadata and the API (feet)."""
        return {
            "kind": self.kind,
            "name": self.name,
            "shape": list(self.shape),
            "axes": list(self.axis_names),
            "ranges_ft": [[float(a[0]), float(a[-1])] for a in self.axes],
            "spacing_ft": list(self.spacing_ft),
            "n_nodes": self.size,
            "n_inside": self.n_inside,
        }

    def with_inside(self, inside: np.ndarray) -> Grid:
        """The same axes with another inside mask."""
        return Grid(self.kind, self.axes, inside, self.name)


# ------------------------------------------------------------------ factories


def _checked_shape(*axes: np.ndarray) -> tuple[int, ...]:
    """The shape of a grid over `axes`, refused above MAX_NODES nodes (before its arrays
    are made: 1001 nodes a side would be a gigabyte of mask)."""
    shape = tuple(a.size for a in axes)
    if math.prod(shape) > MAX_NODES:
        raise ConfigurationError(
            f"grid of shape {shape} has {math.prod(shape)} nodes; at most {MAX_NODES} allowed"
        )
    return shape


def _axis(range_ft: Sequence[float], spacing_ft: float, name: str) -> np.ndarray:
    """Nodes from range_ft[0] to range_ft[1] inclusive, `spacing_ft` apart (ft)."""
    if len(range_ft) != 2:
        raise ConfigurationError(f"{name} range must be (start_ft, stop_ft); got {range_ft!r}")
    start, stop = (float(v) for v in range_ft)
    if not (math.isfinite(start) and math.isfinite(stop) and start <= stop):
        raise ConfigurationError(
            f"{name} range must be finite with start <= stop; got {start} .. {stop} ft"
        )
    if not (math.isfinite(spacing_ft) and spacing_ft > 0):
        raise ConfigurationError(
            f"grid spacing must be a positive number of feet; got {spacing_ft}"
        )
    count = math.floor((stop - start) / spacing_ft + 1e-9) + 1
    if count > MAX_NODES:
        raise ConfigurationError(
            f"{name} range {start} .. {stop} ft at {spacing_ft} ft spacing gives {count} nodes; "
            f"at most {MAX_NODES} allowed"
        )
    return start + spacing_ft * np.arange(count)


def tank_margin_ft(model: Model) -> float:
    """Least distance from a target to the tank's surface: gripper radius + tank clearance."""
    return float(model.arm.link_radii_ft[-1] + model.arm.tank_clearance_ft)


def inside_tank(model: Model, points: np.ndarray, margin_ft: float | None = None) -> np.ndarray:
    """Per world point `(..., 3)`: inside the tank by at least `margin_ft` (bool `(...)`).

    The margin defaults to `tank_margin_ft(model)`: the gripper's tip is the end of its
    capsule, so a target closer to the floor, wall, dome or an obstacle cannot be legal.
    """
    p = as_points(points)
    margin = tank_margin_ft(model) if margin_ft is None else float(margin_ft)
    distance, _ = _point_tank_distance(model.tank, p)
    ok = distance >= margin
    if not model.tank.is_empty:
        ok &= contents_distance(model.tank, p, limit_ft=margin + 1.0) >= margin
    return np.asarray(ok)


def plane_grid(
    x_range_ft: Sequence[float] = (15.0, 36.0),
    z_range_ft: Sequence[float] = (1.0, 29.0),
    spacing_ft: float = 1.0,
    *,
    model: Model | None = None,
    name: str = "",
) -> Grid:
    """A grid in the mast-angle-0 plane: x radial from the tank axis, z up (feet).

    With a model, nodes outside the tank (or nearer its surface than the gripper can go)
    are not targets; without one, every node is.
    """
    x = _axis(x_range_ft, spacing_ft, "x")
    z = _axis(z_range_ft, spacing_ft, "z")
    grid = Grid("plane", (x, z), np.ones(_checked_shape(x, z), dtype=bool), name)
    if model is None:
        return grid
    return grid.with_inside(inside_tank(model, grid.nodes))


def volume_grid(
    x_range_ft: Sequence[float],
    y_range_ft: Sequence[float],
    z_range_ft: Sequence[float],
    spacing_ft: float = 1.0,
    *,
    model: Model | None = None,
    name: str = "",
) -> Grid:
    """A 3-D grid of world points (feet); with a model, only nodes inside the tank are targets."""
    x = _axis(x_range_ft, spacing_ft, "x")
    y = _axis(y_range_ft, spacing_ft, "y")
    z = _axis(z_range_ft, spacing_ft, "z")
    grid = Grid("volume", (x, y, z), np.ones(_checked_shape(x, y, z), dtype=bool), name)
    if model is None:
        return grid
    return grid.with_inside(inside_tank(model, grid.nodes))


def annulus_grid(
    r_range_ft: Sequence[float] = (15.0, 36.0),
    z_range_ft: Sequence[float] = (1.0, 29.0),
    spacing_ft: float = 2.0,
    *,
    model: Model | None = None,
    name: str = "",
) -> Grid:
    """A 3-D grid over the ring of the tank the plane table's cross-section sweeps round
    the mast: nodes with r_range_ft[0] <= hypot(x, y) <= r_range_ft[1], z in z_range_ft
    (feet); with a model, only those inside the tank and clear of its contents."""
    r_lo, r_hi = (float(v) for v in r_range_ft)
    if not 0 <= r_lo < r_hi:
        raise ConfigurationError(f"r_range_ft must be 0 <= start < stop; got {r_range_ft}")
    grid = volume_grid((-r_hi, r_hi), (-r_hi, r_hi), z_range_ft, spacing_ft, name=name)
    nodes = grid.nodes
    radial = np.hypot(nodes[..., 0], nodes[..., 1])
    ring = (radial >= r_lo - 1e-9) & (radial <= r_hi + 1e-9)
    if model is not None:
        ring &= inside_tank(model, nodes)
    return grid.with_inside(ring)


DEFAULT_PLANE_X_FT = (15.0, 36.0)
DEFAULT_PLANE_Z_FT = (1.0, 29.0)
DEFAULT_DOME_X_FT = (1.0, 37.0)
DEFAULT_DOME_Z_FT = (30.0, 38.0)


def default_plane_grid() -> Grid:
    """The SPEC's default table grid: x 15..36 ft, z 1..29 ft, 1 ft (22 x 29 = 638 nodes)."""
    return plane_grid(DEFAULT_PLANE_X_FT, DEFAULT_PLANE_Z_FT, 1.0, name="default")


def default_dome_grid(model: Model, spacing_ft: float = 1.0) -> Grid:
    """The region under the dome: z 30..38 ft, x 1..37 ft, nodes inside the dome with clearance."""
    return plane_grid(DEFAULT_DOME_X_FT, DEFAULT_DOME_Z_FT, spacing_ft, model=model, name="dome")
