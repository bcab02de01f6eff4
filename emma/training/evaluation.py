"""Fast batch evaluation of configurations for training: chain points and clearances.

The trainer evaluates millions of configurations, nearly all of them far from a
collision, so this module trades the detail of `emma.arm.clearance` (which link, which
surface) for speed: one compiled pass per configuration that returns the chain points, the
smallest tank clearance and the smallest self clearance. The self clearance is exact below
`SELF_CAP_FT` and capped there: a link pair whose bounding spheres are farther apart than
the cap is not measured. Both agree with `emma.arm.clearance` to rounding (a test checks).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from emma.arm import _kernels
from emma.arm._kernels import _segment_distance, jit
from emma.arm.clearance import _lower_by_contents, link_tank_clearances, pair_clearances, self_pairs
from emma.arm.kinematics import chain_ops
from emma.arm.model import Model
from emma.arm.spec import N_LINKS, N_POINTS

SELF_CAP_FT = 1.0
"""Self clearances above this are reported as this (feet)."""
CONTENTS_CAP_FT = 1.0
"""Distances to the tank's contents (objects, waste) are exact below this (feet); a link
farther than this from every object and the waste is not measured against them. The
trainer only penalises a clearance below the legal one (0.25 ft) plus a margin."""


class PointsAndClearance(NamedTuple):
    """points `(N, 13, 3)` ft; tank_ft `(N,)` smallest link-to-tank clearance (mast excluded;
    the contents measured up to `CONTENTS_CAP_FT`);
    self_ft `(N,)` smallest clearance between non-adjacent links, capped at `SELF_CAP_FT`."""

    points: np.ndarray
    tank_ft: np.ndarray
    self_ft: np.ndarray


@jit
def _clearance_kernel(points, radii, half, tank, pairs, cap, tank_out, self_out):
    """Tank and self clearance from chain points (N, 13, 3); tank = (R, dome_cz, dome_r)."""
    n_points = points.shape[1]
    distance = np.empty(n_points)
    centres = np.empty((n_points - 1, 3))
    for n in range(points.shape[0]):
        for k in range(1, n_points):
            x = points[n, k, 0]
            y = points[n, k, 1]
            z = points[n, k, 2]
            r = math.sqrt(x * x + y * y)
            dz = z - tank[1]
            d = min(z, tank[0] - r)
            distance[k] = min(d, tank[2] - math.sqrt(r * r + dz * dz))
        best = np.inf
        for link in range(1, n_points - 1):
            c = min(distance[link], distance[link + 1]) - radii[link]
            best = min(best, c)
        tank_out[n] = best
        for link in range(n_points - 1):
            for a in range(3):
                centres[link, a] = 0.5 * (points[n, link, a] + points[n, link + 1, a])
        s = cap
        for p in range(pairs.shape[0]):
            i = pairs[p, 0]
            j = pairs[p, 1]
            dx = centres[i, 0] - centres[j, 0]
            dy = centres[i, 1] - centres[j, 1]
            dz = centres[i, 2] - centres[j, 2]
            bound = math.sqrt(dx * dx + dy * dy + dz * dz) - half[i] - half[j] - radii[i] - radii[j]
            if bound >= s:
                continue
            d = _segment_distance(
                points[n, i, 0], points[n, i, 1], points[n, i, 2],
                points[n, i + 1, 0], points[n, i + 1, 1], points[n, i + 1, 2],
                points[n, j, 0], points[n, j, 1], points[n, j, 2],
                points[n, j + 1, 0], points[n, j + 1, 1], points[n, j + 1, 2],
            ) - radii[i] - radii[j]  # fmt: skip
            s = min(s, d)
        self_out[n] = s


def points_and_clearance(model: Model, q: np.ndarray) -> PointsAndClearance:
    """Chain points and smallest clearances of a flat batch `q` `(N, 20)` (rad).

    No input checks: the trainer builds `q` itself. Use `emma.arm.clearance` for messages.
    """
    q = np.ascontiguousarray(q, dtype=np.float64)
    n = q.shape[0]
    arm, tank = model.arm, model.tank
    radii = np.asarray(arm.link_radii_ft, dtype=np.float64)
    if _kernels.AVAILABLE:
        ops = chain_ops(arm)
        points = np.empty((n, N_POINTS, 3))
        _kernels.frames_kernel(q, ops.table, ops.z_top, points, np.empty((0, N_LINKS, 3, 3)))
        tank_ft = np.empty(n)
        self_ft = np.empty(n)
        half = 0.5 * np.asarray(arm.link_lengths_ft, dtype=np.float64)
        shape = np.array([tank.radius_ft, tank.dome_center_z_ft, tank.dome_radius_ft])
        _clearance_kernel(points, radii, half, shape, self_pairs(), SELF_CAP_FT, tank_ft, self_ft)
        if not tank.is_empty:
            _lower_by_contents(model, points, (1, N_LINKS), tank_ft, cap_ft=CONTENTS_CAP_FT)
    else:
        points = model.chain_points(q)
        tank_ft = link_tank_clearances(model, points)[0].min(axis=-1)
        self_ft = np.minimum(pair_clearances(model, points).min(axis=-1), SELF_CAP_FT)
    return PointsAndClearance(points, tank_ft, self_ft)
