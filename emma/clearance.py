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

Obstacles (boxes and cylinders on the floor) are convex solids: the distance from a
segment to one is convex along the segment and is minimised by golden-section search.

Self. Exact segment-to-segment distances between non-adjacent links (the mast included),
minus both radii.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from emma import _kernels
from emma.errors import ClearanceError, ShapeError
from emma.model import LINK_NAMES, N_JOINTS, N_LINKS, N_POINTS, BoxObstacle, Model, TankConfig
from emma.validate import as_points

FLOOR, WALL, DOME, RISER = 0, 1, 2, 3
FIRST_OBSTACLE = 4


def surface_name(tank: TankConfig, surface: int) -> str:
    """Name of a tank surface index: floor, wall, dome, riser or obstacle k (box/cylinder)."""
    if surface < FIRST_OBSTACLE:
        return ("floor", "wall", "dome", "riser")[surface]
    k = surface - FIRST_OBSTACLE
    return f"obstacle {k} ({tank.obstacles[k].kind})"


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


def _obstacle_sdf(obstacle: BoxObstacle | object, p: np.ndarray) -> np.ndarray:
    """Signed distance from points `(..., 3)` to a solid obstacle (negative inside)."""
    if isinstance(obstacle, BoxObstacle):
        center = np.array([obstacle.center_x_ft, obstacle.center_y_ft, obstacle.height_ft / 2.0])
        half = np.array([obstacle.size_x_ft, obstacle.size_y_ft, obstacle.height_ft]) / 2.0
        d = np.abs(p - center) - half
    else:
        from emma.model import CylinderObstacle

        assert isinstance(obstacle, CylinderObstacle)
        radial = np.hypot(p[..., 0] - obstacle.center_x_ft, p[..., 1] - obstacle.center_y_ft)
        d = np.stack(
            [
                radial - obstacle.radius_ft,
                np.abs(p[..., 2] - obstacle.height_ft / 2.0) - obstacle.height_ft / 2.0,
            ],
            axis=-1,
        )
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
    return outside + np.minimum(d.max(axis=-1), 0.0)


_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def segment_obstacle_distance(obstacle: object, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest signed distance from segments [a, b] `(..., 3)` to a convex solid `(...)`.

    The signed distance of a convex solid is convex, so golden-section search on the
    segment parameter converges to the minimum (to about 1e-12 of the segment length).
    """
    lo = np.zeros(a.shape[:-1])
    hi = np.ones(a.shape[:-1])
    direction = b - a

    def f(t: np.ndarray) -> np.ndarray:
        return _obstacle_sdf(obstacle, a + t[..., None] * direction)

    t1 = hi - _GOLDEN * (hi - lo)
    t2 = lo + _GOLDEN * (hi - lo)
    f1, f2 = f(t1), f(t2)
    for _ in range(60):
        left = f1 < f2  # the minimum lies in [lo, t2]
        hi = np.where(left, t2, hi)
        lo = np.where(left, lo, t1)
        t_new = np.where(left, hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo))
        f_new = f(t_new)
        t1, t2 = np.where(left, t_new, t2), np.where(left, t1, t_new)
        f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
    ends = np.minimum(f(np.zeros_like(lo)), f(np.ones_like(lo)))
    return np.minimum(np.minimum(f1, f2), ends)


def link_tank_clearances(model: Model, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tank clearance of every link `(..., 12)` (feet; +inf for the mast) and its surface.

    points: chain points `(..., 13, 3)`.
    """
    tank = model.tank
    distance, surface = _point_tank_distance(tank, points)
    start, end = distance[..., :-1], distance[..., 1:]
    link_distance = np.minimum(start, end)
    link_surface = np.where(start <= end, surface[..., :-1], surface[..., 1:])
    for k, obstacle in enumerate(tank.obstacles):
        d = segment_obstacle_distance(obstacle, points[..., :-1, :], points[..., 1:, :])
        closer = d < link_distance
        link_distance = np.where(closer, d, link_distance)
        link_surface = np.where(closer, FIRST_OBSTACLE + k, link_surface)
    radii = np.asarray(model.arm.link_radii_ft)
    clearance = link_distance - radii
    clearance[..., 0] = np.inf  # the mast hangs in the riser: not checked against the tank
    return clearance, link_surface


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

    Cached by identity, like `emma.kinematics.chain_ops`: hashing a Model costs more than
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
    if _kernels.AVAILABLE and not model.tank.obstacles:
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
    """`clearance_from_points` in numpy (and with obstacles), for points (..., 13, 3)."""
    tank, surface = link_tank_clearances(model, points)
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
    return _clearance_of_points(model, model.chain_points(q))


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
