"""A sweep over the waste: a raster (boustrophedon) path at a standoff above the surface.

`plan_sweep(ik, region, ...)` lays parallel lines over a rectangle of the floor (x, y),
evenly spaced at no more than `spacing_ft` with half a spacing to each edge, runs them
alternately forth and back, and lifts every point to `standoff_ft` above the waste
surface under it (above the floor where there is no waste). The TCP points are taken
every `step_ft` and at every place where the line crosses a cell edge or diagonal of the
height map, so the path follows the surface's triangles exactly: between two points the
standoff is the one asked for. Points the table IK cannot serve (out of reach, too near
the contents) split a line: the sweep skips them and says how much it left out.

The plan's `coverage` is the share of the rectangle's area within half a line spacing of
the swept lines (measured on a 0.1-ft raster); `duration_s` is estimated at the TCP speed
limit. Running a plan is the controller's (a later part of the task): this module plans
and previews.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from emma.errors import ConfigurationError
from emma.ik import TableIK
from emma.model import WasteSurface
from emma.paths import DEFAULT_TCP_SPEED_FT_S

COVERAGE_RASTER_FT = 0.1
MAX_POINTS = 50_000
"""A sweep's points at most (a 75 x 75 ft floor at 1-ft lines every 0.25 ft: 23 000)."""


@dataclass(frozen=True)
class SweepPlan:
    """A planned sweep: the TCP's points in order `(N, 3)` (ft), the line each belongs to
    `(N,)` (-1 on the moves between lines), and the figures of the plan."""

    region_ft: tuple[float, float, float, float]
    spacing_ft: float
    standoff_ft: float
    points_ft: np.ndarray
    line_of_point: np.ndarray
    lines: int
    length_ft: float
    duration_s: float
    coverage: float
    skipped_ft: float
    """Length of raster line left out where the table IK could not serve it."""

    def describe(self) -> dict[str, object]:
        return {
            "region_ft": list(self.region_ft),
            "spacing_ft": self.spacing_ft,
            "standoff_ft": self.standoff_ft,
            "lines": self.lines,
            "points": len(self.points_ft),
            "length_ft": self.length_ft,
            "duration_s": self.duration_s,
            "coverage": self.coverage,
            "skipped_ft": self.skipped_ft,
        }


def surface_height(waste: WasteSurface | None, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Height of what the sweep follows: the waste surface, or the floor (0) without one."""
    if waste is None:
        return np.zeros(np.broadcast(x, y).shape)
    return waste.height_at(x, y)


def _line_samples(
    waste: WasteSurface | None, x0: float, x1: float, y: float, step_ft: float
) -> np.ndarray:
    """x of the points of one line from x0 to x1 at height y: every step and at every
    crossing of the height map's cell edges and diagonals (where its slope changes)."""
    n = max(2, math.ceil(abs(x1 - x0) / step_ft) + 1)
    xs = [np.linspace(x0, x1, n)]
    if waste is not None:
        h = waste.spacing_ft
        gx0, gy0 = waste.origin_ft
        lo, hi = min(x0, x1), max(x0, x1)
        edges = gx0 + h * np.arange(math.ceil((lo - gx0) / h), math.floor((hi - gx0) / h) + 1)
        # Diagonal of cell (i, j): from (i, j) to (i+1, j+1), so x - gx0 = y - gy0 + k h.
        k = np.arange(
            math.floor((lo - gx0 - (y - gy0)) / h), math.ceil((hi - gx0 - (y - gy0)) / h) + 1
        )
        diagonals = gx0 + (y - gy0) + k * h
        extra = np.concatenate([edges, diagonals])
        xs.append(extra[(extra > lo) & (extra < hi)])
    out = np.unique(np.concatenate(xs))
    return out if x1 >= x0 else out[::-1]


def plan_sweep(
    ik: TableIK,
    region_ft: tuple[float, float, float, float],
    *,
    spacing_ft: float = 1.0,
    standoff_ft: float = 1.0,
    step_ft: float = 0.25,
    tcp_speed_ft_s: float = DEFAULT_TCP_SPEED_FT_S,
) -> SweepPlan:
    """Plan a sweep over the rectangle region_ft = (x_min, x_max, y_min, y_max) (ft).

    Raises `ConfigurationError` for a bad region or spacing, or when no point of the
    raster can be served by the table IK.
    """
    x_min, x_max, y_min, y_max = (float(v) for v in region_ft)
    if not all(math.isfinite(v) for v in region_ft) or x_max <= x_min or y_max <= y_min:
        raise ConfigurationError(
            f"region_ft must be (x_min, x_max, y_min, y_max) with min < max; got {region_ft}"
        )
    if not (0.1 <= spacing_ft <= 10.0):
        raise ConfigurationError(f"spacing_ft must be 0.1 .. 10 ft; got {spacing_ft}")
    if not (0.25 <= standoff_ft <= 10.0):
        raise ConfigurationError(f"standoff_ft must be 0.25 .. 10 ft; got {standoff_ft}")
    if not (0.01 <= step_ft <= 1.0):
        raise ConfigurationError(f"step_ft must be 0.01 .. 1 ft; got {step_ft}")
    radius = ik.model.tank.radius_ft
    if min(x_min, y_min) < -radius or max(x_max, y_max) > radius:
        raise ConfigurationError(
            f"region_ft must lie over the tank's floor, x and y within -{radius:g}..{radius:g} "
            f"ft; got {region_ft}"
        )
    count = max(1, math.ceil((y_max - y_min) / spacing_ft))
    planned = count * (math.ceil((x_max - x_min) / step_ft) + 1)
    if planned > MAX_POINTS:
        raise ConfigurationError(
            f"the sweep would take about {planned} points ({count} lines every "
            f"{step_ft:g} ft); at most {MAX_POINTS}: a smaller region or a wider spacing"
        )
    waste = ik.model.tank.waste
    pitch = (y_max - y_min) / count
    ys = y_min + pitch * (np.arange(count) + 0.5)
    pieces: list[np.ndarray] = []
    labels: list[np.ndarray] = []
    skipped = 0.0
    for line, y in enumerate(ys):
        forth = line % 2 == 0
        xs = (
            _line_samples(waste, x_min, x_max, float(y), step_ft)
            if forth
            else _line_samples(waste, x_max, x_min, float(y), step_ft)
        )
        points = np.column_stack([xs, np.full(len(xs), y), np.zeros(len(xs))])
        points[:, 2] = surface_height(waste, points[:, 0], points[:, 1]) + standoff_ft
        served = np.asarray(ik.solve(points).ok)
        if not served.all():
            gaps = np.abs(np.diff(xs))
            skipped += float(np.sum(gaps * ~(served[:-1] & served[1:])))
        if served.any():
            kept = points[served]
            pieces.append(kept)
            labels.append(np.full(len(kept), line))
    if not pieces:
        raise ConfigurationError(
            f"no point of the sweep over x {x_min:g}..{x_max:g}, y {y_min:g}..{y_max:g} ft at "
            f"{standoff_ft:g} ft above the waste can be reached with this table"
        )
    # Between lines: a move along the region's edge at the standoff (sampled like a line).
    path: list[np.ndarray] = [pieces[0]]
    line_of: list[np.ndarray] = [labels[0]]
    for piece, label in zip(pieces[1:], labels[1:], strict=True):
        a, b = path[-1][-1], piece[0]
        n = max(2, math.ceil(float(np.linalg.norm(b[:2] - a[:2])) / step_ft) + 1)
        t = np.linspace(0.0, 1.0, n)[1:-1, None]
        link = a + t * (b - a)
        link[:, 2] = surface_height(waste, link[:, 0], link[:, 1]) + standoff_ft
        path += [link, piece]
        line_of += [np.full(len(link), -1), label]
    points = np.concatenate(path)
    line_of_point = np.concatenate(line_of)
    length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    coverage = _coverage(points, line_of_point, (x_min, x_max, y_min, y_max), pitch)
    points.flags.writeable = False
    line_of_point.flags.writeable = False
    return SweepPlan(
        region_ft=(x_min, x_max, y_min, y_max),
        spacing_ft=pitch,
        standoff_ft=float(standoff_ft),
        points_ft=points,
        line_of_point=line_of_point,
        lines=count,
        length_ft=length,
        duration_s=length / tcp_speed_ft_s,
        coverage=coverage,
        skipped_ft=skipped,
    )


def _coverage(
    points: np.ndarray,
    line_of_point: np.ndarray,
    region: tuple[float, float, float, float],
    pitch: float,
) -> float:
    """Share of the region's area within half a line spacing (in x, y) of the swept lines."""
    from scipy.spatial import cKDTree

    x_min, x_max, y_min, y_max = region
    # Dense samples of the swept segments (consecutive points of one line).
    same = (line_of_point[:-1] >= 0) & (line_of_point[:-1] == line_of_point[1:])
    a, b = points[:-1][same, :2], points[1:][same, :2]
    if not len(a):
        return 0.0
    n = max(2, math.ceil(float(np.linalg.norm(b - a, axis=1).max()) / 0.02) + 1)
    t = np.linspace(0.0, 1.0, n)[None, :, None]
    dense = (a[:, None] + t * (b - a)[:, None]).reshape(-1, 2)
    gx = np.arange(x_min + COVERAGE_RASTER_FT / 2, x_max, COVERAGE_RASTER_FT)
    gy = np.arange(y_min + COVERAGE_RASTER_FT / 2, y_max, COVERAGE_RASTER_FT)
    X, Y = np.meshgrid(gx, gy)
    distance, _ = cKDTree(dense).query(np.column_stack([X.ravel(), Y.ravel()]))
    # The dense samples are 0.02 ft apart: a distance is at most 0.01 ft too long.
    return float(np.mean(distance <= pitch / 2.0 + 0.01))
