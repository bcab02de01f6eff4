"""Clearance of the arm's capsules from the tank and from each other (feet).

Every link is a capsule: the segment between two chain points, swept by the link's radius.

Tank. The inside of the tank is the intersection of three convex sets: above the floor
(z >= 0), inside the wall (hypot(x, y) <= R) and inside the dome's sphere. For a point
inside, the distance to the tank's boundary is the smallest of the distances to the three
surfaces, and each of those is a concave function along a segment, so a capsule's
clearance is exact from its two end points: min(d(end points)) - radius. The riser is a
pipe only the mast fits in: the other links must stay below its opening, which lies on the
dome, so their riser clearance is their dome clearance (reported as "riser" when the
nearest dome point is inside the opening). The mast itself is not checked against the tank.

The tank's contents (`emma.arm.model`: boxes and cylinders anywhere, the waste surface) are
handled by the compiled loops of `emma.arm._world_kernels`: objects are convex solids, whose
distance along a segment is convex and is minimised by golden-section search; the waste
surface is a height map of triangles, whose distance from a segment is exact.

Self. Exact segment-to-segment distances between non-adjacent links (the mast included),
minus both radii.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import numpy as np

from emma.arm import _kernels, _world_kernels
from emma.arm.kinematics import chain_points
from emma.arm.spec import LINK_NAMES, N_JOINTS, N_LINKS, N_POINTS, ArmConfig
from emma.arm.tank import Box, Obstacle, TankConfig
from emma.errors import ClearanceError, ShapeError
from emma.validate import as_points

FLOOR, WALL, DOME, RISER = 0, 1, 2, 3
FIRST_OBSTACLE = 4


class Model(Protocol):
    """What clearance needs of an arm in its tank: `emma.arm.model.Model` is one.

    A protocol rather than the class, so that the model can call down into this module
    (`Model.clearance`) without an import circle.
    """

    @property
    def arm(self) -> ArmConfig: ...

    @property
    def tank(self) -> TankConfig: ...

    def within_limits(self, q: np.ndarray, *, atol: float = ...) -> np.ndarray: ...

    def require_within_limits(self, q: np.ndarray, *, atol: float = ...) -> None: ...


def surface_name(tank: TankConfig, surface: int) -> str:
    """Name of a surface index: floor, wall, dome, riser, an object by its name and kind
    (FIRST_OBSTACLE + k for object k) or the waste surface (FIRST_OBSTACLE + objects)."""
    if surface < FIRST_OBSTACLE:
        return ("floor", "wall", "dome", "riser")[surface]
    k = surface - FIRST_OBSTACLE
    if k == len(tank.obstacles):
        return "waste surface"
    return f"{tank.obstacles[k].name} ({tank.obstacles[k].kind})"


@lru_cache(maxsize=1)
def self_pairs() -> np.ndarray:
    """Link pairs checked for self clearance: every (i, j) with j >= i + 2, shape (55, 2)."""
    pairs = np.array([(i, j) for i in range(N_LINKS) for j in range(i + 2, N_LINKS)])
    pairs.flags.writeable = False
    return pairs


@dataclass(frozen=True)
class Clearance:
    """Smallest clearances of each configuration and where they are.

    tank_ft, self_ft: `(...)` feet, negative when penetrating.
    tank_link: `(...)` index of the link nearest the tank; tank_surface: `(...)` its surface.
    self_pair: `(..., 2)` the two links nearest each other.
    """

    tank_ft: np.ndarray
    self_ft: np.ndarray
    tank_link: np.ndarray
    tank_surface: np.ndarray
    self_pair: np.ndarray

    def describe(self, tank: TankConfig, index: tuple[int, ...] = ()) -> str:
        """Words for one configuration of the batch, for messages and the UI."""
        link = LINK_NAMES[int(self.tank_link[index])]
        surface = surface_name(tank, int(self.tank_surface[index]))
        i, j = (int(v) for v in self.self_pair[index])
        return (
            f"tank clearance {float(self.tank_ft[index]):.3f} ft ({link} to {surface}), "
            f"self clearance {float(self.self_ft[index]):.3f} ft "
            f"({LINK_NAMES[i]} to {LINK_NAMES[j]})"
        )


# ------------------------------------------------------------------ tank


def _point_tank_distance(tank: TankConfig, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of points `(..., 3)` to the tank's boundary (positive inside).

    Returns the distance `(...)` and the index of the nearest surface `(...)`.
    """
    radial = np.hypot(points[..., 0], points[..., 1])
    dz = points[..., 2] - tank.dome_center_z_ft
    dome = tank.dome_radius_ft - np.sqrt(radial * radial + dz * dz)
    stacked = np.stack([points[..., 2], tank.radius_ft - radial, dome], axis=-1)
    surface = np.argmin(stacked, axis=-1)
    distance = np.take_along_axis(stacked, surface[..., None], axis=-1)[..., 0]
    under_riser = (surface == DOME) & (radial < tank.riser_radius_ft)
    return distance, np.where(under_riser, RISER, surface)


@dataclass(frozen=True)
class WorldParameters:
    """The tank's contents packed for `emma.arm._world_kernels` (see its docstring)."""

    objects: np.ndarray
    bounds: np.ndarray
    heights: np.ndarray
    cell_max: np.ndarray
    grid: np.ndarray

    @property
    def empty(self) -> bool:
        return len(self.objects) == 0 and self.heights.size == 0


_WORLD_CACHE: dict[int, tuple[TankConfig, WorldParameters]] = {}


def world_parameters(tank: TankConfig) -> WorldParameters:
    """The contents of `tank` as the kernels read them (cached by identity)."""
    entry = _WORLD_CACHE.get(id(tank))
    if entry is not None and entry[0] is tank:
        return entry[1]
    objects = np.zeros((len(tank.obstacles), 9))
    bounds = np.zeros((len(tank.obstacles), 10))
    for m, obstacle in enumerate(tank.obstacles):
        if isinstance(obstacle, Box):
            yaw = math.radians(obstacle.yaw_deg)
            half = np.asarray(obstacle.size_ft) / 2.0
            objects[m] = (
                _world_kernels.BOX,
                *obstacle.center_ft,
                *half,
                math.cos(yaw),
                math.sin(yaw),
            )
            corners = np.array([[sx, sy] for sx in (-1, 1) for sy in (-1, 1)]) * half[:2]
            turned = corners @ np.array(
                [[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]]
            )
            reach = np.abs(turned).max(axis=0)
            low = np.array(
                [*(np.array(obstacle.center_ft[:2]) - reach), obstacle.center_ft[2] - half[2]]
            )
            high = np.array(
                [*(np.array(obstacle.center_ft[:2]) + reach), obstacle.center_ft[2] + half[2]]
            )
            bounds[m] = (*obstacle.center_ft, obstacle.bounding_radius_ft, *low, *high)
        else:
            objects[m] = (
                _world_kernels.CYLINDER,
                *obstacle.start_ft,
                *obstacle.end_ft,
                obstacle.radius_ft,
                0.0,
            )
            ends = np.array([obstacle.start_ft, obstacle.end_ft])
            low, high = ends.min(axis=0) - obstacle.radius_ft, ends.max(axis=0) + obstacle.radius_ft
            bounds[m] = (*obstacle.center_ft, obstacle.bounding_radius_ft, *low, *high)
    waste = tank.waste
    if waste is None:
        heights = np.zeros((0, 0))
        cell_max = np.zeros((0, 0))
        grid = np.array([0.0, 0.0, 1.0, 0.0])
    else:
        # A writable copy: the kernels are compiled once, for writable arrays only (a
        # read-only one would compile them again, on whichever thread meets it first).
        heights = np.array(waste.heights_ft, dtype=np.float64, order="C")
        cell_max = np.maximum.reduce(
            [heights[:-1, :-1], heights[1:, :-1], heights[:-1, 1:], heights[1:, 1:]]
        )
        grid = np.array([*waste.origin_ft, waste.spacing_ft, float(heights.max())])
    parameters = WorldParameters(objects, bounds, heights, np.ascontiguousarray(cell_max), grid)
    if len(_WORLD_CACHE) > 64:
        _WORLD_CACHE.clear()
    _WORLD_CACHE[id(tank)] = (tank, parameters)
    return parameters


def segment_object_distance(obstacle: Obstacle, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest signed distance `(...)` from segments [a, b] `(..., 3)` to one object."""
    a, b = np.broadcast_arrays(as_points(a, "a"), as_points(b, "b"))
    packed = world_parameters(TankConfig(obstacles=(obstacle,))).objects[0]
    flat_a = np.ascontiguousarray(a.reshape(-1, 3))
    flat_b = np.ascontiguousarray(b.reshape(-1, 3))
    out = np.empty(len(flat_a))
    _world_kernels.segment_object_kernel(packed, flat_a, flat_b, out)
    return out.reshape(a.shape[:-1])


def contents_distance(tank: TankConfig, points: np.ndarray, limit_ft: float = 1e3) -> np.ndarray:
    """Signed distance `(...)` of world points `(..., 3)` to the nearest object or the waste
    (negative inside), capped at `limit_ft`; `limit_ft` everywhere for an empty tank."""
    p = as_points(points)
    world = world_parameters(tank)
    flat = np.ascontiguousarray(p.reshape(-1, 3))
    out = np.full(len(flat), float(limit_ft))
    if not world.empty:
        _world_kernels.world_point_kernel(
            flat, world.objects, world.heights, world.cell_max, world.grid, float(limit_ft), out
        )
    return out.reshape(p.shape[:-1])


def _lower_by_contents(
    model: Model,
    points: np.ndarray,
    links: tuple[int, int],
    tank_ft: np.ndarray,
    tank_link: np.ndarray | None = None,
    tank_surface: np.ndarray | None = None,
    cap_ft: float = math.inf,
) -> None:
    """Lower flat per-configuration tank clearances `(N,)` in place where a link of
    `links` is nearer the tank's contents (an empty tank: nothing to do), and the nearest
    link and surface with them when given. With a finite `cap_ft`: min(clearance, cap)."""
    world = world_parameters(model.tank)
    if world.empty:
        return
    if tank_link is None or tank_surface is None:
        tank_link = np.empty(len(tank_ft), dtype=np.int64)
        tank_surface = np.empty(len(tank_ft), dtype=np.int64)
    radii, _ = _kernel_parameters(model)
    _world_kernels.world_clearance_kernel(
        np.ascontiguousarray(points.reshape(-1, N_POINTS, 3), dtype=np.float64),
        radii,
        world.objects,
        world.bounds,
        world.heights,
        world.cell_max,
        world.grid,
        np.array(links, dtype=np.int64),
        float(cap_ft),
        tank_ft,
        tank_link,
        tank_surface,
    )


def _empty_tank_link_clearances(model: Model, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`link_tank_clearances` from the floor, wall and dome only."""
    distance, surface = _point_tank_distance(model.tank, points)
    start, end = distance[..., :-1], distance[..., 1:]
    link_distance = np.minimum(start, end)
    link_surface = np.where(start <= end, surface[..., :-1], surface[..., 1:])
    radii = np.asarray(model.arm.link_radii_ft)
    clearance = link_distance - radii
    clearance[..., 0] = np.inf  # the mast hangs in the riser: not checked against the tank
    return clearance, link_surface


def link_tank_clearances(model: Model, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tank clearance of every link `(..., 12)` (feet; +inf for the mast) and its surface.

    points: chain points `(..., 13, 3)`.
    """
    clearance, link_surface = _empty_tank_link_clearances(model, points)
    if not model.tank.is_empty:
        batch = clearance.shape[:-1]
        clearance = clearance.reshape(-1, N_LINKS).copy()
        link_surface = link_surface.reshape(-1, N_LINKS).copy()
        ignored = np.empty(len(clearance), dtype=np.int64)
        for k in range(1, N_LINKS):
            column, surfaces = clearance[:, k].copy(), link_surface[:, k].copy()
            _lower_by_contents(model, points, (k, k + 1), column, ignored, surfaces)
            clearance[:, k], link_surface[:, k] = column, surfaces
        clearance = clearance.reshape(*batch, N_LINKS)
        link_surface = link_surface.reshape(*batch, N_LINKS)
    return clearance, link_surface


def tank_clearances(model: Model, points: np.ndarray, cap_ft: float = math.inf) -> np.ndarray:
    """Smallest tank clearance `(...)` (feet) of chain points `(..., 13, 3)`: the tank and
    its contents, the per-configuration minimum of `link_tank_clearances`, faster.

    cap_ft: the answer is min(clearance, cap_ft), exact below the cap (never more than the
    true clearance); a low cap saves the contents' search far from them.
    """
    if model.tank.is_empty:
        return np.minimum(_empty_tank_link_clearances(model, points)[0].min(axis=-1), cap_ft)
    base = _clearance_of_tank(model, points)
    tank_ft = np.array(base.tank_ft, dtype=np.float64).reshape(-1)
    _lower_by_contents(model, points, (1, N_LINKS), tank_ft, cap_ft=cap_ft)
    return np.minimum(tank_ft, cap_ft).reshape(points.shape[:-2])


# ------------------------------------------------------------------ self


def _segment_distances_numpy(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> np.ndarray:
    """Vectorised exact segment-to-segment distance (same algorithm as the kernel)."""
    d = p1 - p0
    e = q1 - q0
    r = p0 - q0
    a = np.einsum("...i,...i", d, d)
    ee = np.einsum("...i,...i", e, e)
    f = np.einsum("...i,...i", e, r)
    c = np.einsum("...i,...i", d, r)
    b = np.einsum("...i,...i", d, e)
    eps = 1e-18
    safe_a = np.where(a > eps, a, 1.0)
    safe_e = np.where(ee > eps, ee, 1.0)
    denom = a * ee - b * b
    s = np.where(
        denom > eps * a * ee,
        np.clip((b * f - c * ee) / np.where(denom > 0, denom, 1.0), 0.0, 1.0),
        0.0,
    )
    t = (b * s + f) / safe_e
    s = np.where(t < 0.0, np.clip(-c / safe_a, 0.0, 1.0), s)
    s = np.where(t > 1.0, np.clip((b - c) / safe_a, 0.0, 1.0), s)
    t = np.clip(t, 0.0, 1.0)
    # Degenerate segments (points).
    s = np.where(a <= eps, 0.0, s)
    t = np.where(a <= eps, np.clip(f / safe_e, 0.0, 1.0), t)
    t = np.where(ee <= eps, 0.0, t)
    s = np.where((ee <= eps) & (a > eps), np.clip(-c / safe_a, 0.0, 1.0), s)
    w = r + s[..., None] * d - t[..., None] * e
    return np.sqrt(np.einsum("...i,...i", w, w))


def pair_clearances(model: Model, points: np.ndarray) -> np.ndarray:
    """Self clearance of every checked link pair `(..., 55)` (feet), pairs of `self_pairs()`."""
    pairs = self_pairs()
    batch = points.shape[:-2]
    flat = np.ascontiguousarray(points.reshape(-1, points.shape[-2], 3))
    if _kernels.AVAILABLE:
        distance = np.empty((flat.shape[0], len(pairs)))
        _kernels.self_distances_kernel(flat, pairs, distance)
    else:
        i, j = pairs[:, 0], pairs[:, 1]
        distance = _segment_distances_numpy(flat[:, i], flat[:, i + 1], flat[:, j], flat[:, j + 1])
    radii = np.asarray(model.arm.link_radii_ft)
    clearance = distance - radii[pairs[:, 0]] - radii[pairs[:, 1]]
    return clearance.reshape(*batch, len(pairs))


# ------------------------------------------------------------------ whole configurations


_PARAMETERS_CACHE: dict[int, tuple[Model, np.ndarray, np.ndarray]] = {}


def _kernel_parameters(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """Link radii (12,) and tank parameters (4,) as the compiled kernel reads them.

    Cached by identity, like `emma.arm.kinematics.chain_ops`: hashing a Model costs more than
    the clearance of one configuration.
    """
    entry = _PARAMETERS_CACHE.get(id(model))
    if entry is not None and entry[0] is model:
        return entry[1], entry[2]
    tank = model.tank
    parameters = np.empty(4)
    parameters[_kernels.TANK_RADIUS] = tank.radius_ft
    parameters[_kernels.TANK_DOME_CENTER_Z] = tank.dome_center_z_ft
    parameters[_kernels.TANK_DOME_RADIUS] = tank.dome_radius_ft
    parameters[_kernels.TANK_RISER_RADIUS] = tank.riser_radius_ft
    radii = np.asarray(model.arm.link_radii_ft, dtype=np.float64)
    if len(_PARAMETERS_CACHE) > 64:
        _PARAMETERS_CACHE.clear()
    _PARAMETERS_CACHE[id(model)] = (model, radii, parameters)
    return radii, parameters


def _clearance_compiled(model: Model, points: np.ndarray) -> Clearance:
    """`clearance_from_points` in one compiled pass (a tank without obstacles)."""
    batch = points.shape[:-2]
    flat = np.ascontiguousarray(points.reshape(-1, points.shape[-2], 3), dtype=np.float64)
    n = flat.shape[0]
    radii, tank = _kernel_parameters(model)
    tank_ft, self_ft = np.empty(n), np.empty(n)
    tank_link, tank_surface, pair = (np.empty(n, dtype=np.int64) for _ in range(3))
    _kernels.clearance_kernel(
        flat, radii, self_pairs(), tank, tank_ft, tank_link, tank_surface, self_ft, pair
    )
    return Clearance(
        tank_ft=tank_ft.reshape(batch),
        self_ft=self_ft.reshape(batch),
        tank_link=tank_link.reshape(batch),
        tank_surface=tank_surface.reshape(batch),
        self_pair=self_pairs()[pair].reshape(*batch, 2),
    )


def clearance_from_points(model: Model, points: np.ndarray) -> Clearance:
    """Smallest tank and self clearance from chain points `(..., 13, 3)` in feet.

    Raises `ShapeError` or `NonFiniteError` for points of another shape or not finite.
    """
    points = as_points(points)
    if points.ndim < 2 or points.shape[-2] != N_POINTS:
        raise ShapeError(f"points must have shape (..., {N_POINTS}, 3); got {points.shape}")
    return _clearance_of_points(model, points)


_NUMPY_CHUNK = 1024
"""Configurations per numpy pass: 55 pairs x 3 coordinates stay in cache."""


def _clearance_of_points(model: Model, points: np.ndarray) -> Clearance:
    result = _clearance_of_tank(model, points)
    if not model.tank.is_empty:
        tank_ft = np.array(result.tank_ft, dtype=np.float64).reshape(-1)
        link = np.array(result.tank_link, dtype=np.int64).reshape(-1)
        surface = np.array(result.tank_surface, dtype=np.int64).reshape(-1)
        _lower_by_contents(model, points, (1, N_LINKS), tank_ft, link, surface)
        batch = points.shape[:-2]
        result = dataclasses.replace(
            result,
            tank_ft=tank_ft.reshape(batch),
            tank_link=link.reshape(batch),
            tank_surface=surface.reshape(batch),
        )
    return result


def _clearance_of_tank(model: Model, points: np.ndarray) -> Clearance:
    """Clearance from the tank's own surfaces and self, without its contents."""
    if _kernels.AVAILABLE:
        return _clearance_compiled(model, points)
    batch = points.shape[:-2]
    flat = points.reshape(-1, N_POINTS, 3)
    if len(flat) <= _NUMPY_CHUNK:
        return _clearance_numpy(model, points)
    parts = [
        _clearance_numpy(model, flat[start : start + _NUMPY_CHUNK])
        for start in range(0, len(flat), _NUMPY_CHUNK)
    ]
    joined = {
        f.name: np.concatenate([getattr(part, f.name) for part in parts])
        for f in dataclasses.fields(Clearance)
    }
    return Clearance(**{name: v.reshape(*batch, *v.shape[1:]) for name, v in joined.items()})


def _clearance_numpy(model: Model, points: np.ndarray) -> Clearance:
    """`_clearance_of_tank` in numpy, for points (..., 13, 3)."""
    tank, surface = _empty_tank_link_clearances(model, points)
    pairs = pair_clearances(model, points)
    link = np.argmin(tank, axis=-1)
    pair = np.argmin(pairs, axis=-1)
    return Clearance(
        tank_ft=np.take_along_axis(tank, link[..., None], axis=-1)[..., 0],
        self_ft=np.take_along_axis(pairs, pair[..., None], axis=-1)[..., 0],
        tank_link=link,
        tank_surface=np.take_along_axis(surface, link[..., None], axis=-1)[..., 0],
        self_pair=self_pairs()[pair],
    )


def clearance(model: Model, q: np.ndarray) -> Clearance:
    """Smallest tank and self clearance (feet) of configurations `q` `(..., 20)`."""
    return _clearance_of_points(model, chain_points(model.arm, q))


def is_legal(model: Model, q: np.ndarray) -> np.ndarray:
    """Legality per SPEC section 3 `(...)`: joint limits, tank >= 0.25 ft, self >= 0.1 ft."""
    c = clearance(model, q)
    return (
        model.within_limits(q)
        & (c.tank_ft >= model.arm.tank_clearance_ft)
        & (c.self_ft >= model.arm.self_clearance_ft)
    )


def require_legal(model: Model, q: np.ndarray) -> None:
    """Raise `JointLimitError` or `ClearanceError` saying why a configuration is not legal."""
    model.require_within_limits(q)
    q = np.asarray(q, dtype=float).reshape(-1, N_JOINTS)
    c = clearance(model, q)
    arm = model.arm
    bad = (c.tank_ft < arm.tank_clearance_ft) | (c.self_ft < arm.self_clearance_ft)
    if bad.any():
        row = int(np.argmax(bad))
        raise ClearanceError(
            f"configuration {row} is not legal: {c.describe(model.tank, (row,))}; "
            f"required at least {arm.tank_clearance_ft} ft from the tank and "
            f"{arm.self_clearance_ft} ft between non-adjacent links"
        )
