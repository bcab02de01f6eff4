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
the swept lines (measured on a 0.1-ft raster); `duration_s` is estimated under the TCP
speed limit and every joint's velocity and acceleration limits, for the configurations the
controller will run (`gripper_down`). The controller runs a plan
(`emma.control.controller.Controller.start_sweep`); this module plans and previews it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from emma.arm.kinematics import damped_pinv, tcp_and_jacobian
from emma.arm.model import Model
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT, INDEPENDENT_OF_JOINT, N_POSITIONING
from emma.arm.tank import WasteSurface
from emma.errors import ConfigurationError
from emma.ik.table_ik import TableIK
from emma.motion.paths import DEFAULT_TCP_SPEED_FT_S
from emma.motion.preview import path_duration_s
from emma.training.profiles import gripper_from_down_rad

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
    gripper_down_deg: tuple[float, float] = (math.nan, math.nan)
    """The gripper's angle from straight down along the path (median, largest; deg), as
    the controller runs it (`gripper_down`: down where the arm allows)."""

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
            "gripper_down_deg": list(self.gripper_down_deg),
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
    tcp_acceleration_ft_s2: float = 0.5,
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
    # Between lines: a move at the standoff (sampled like a line), lifted where the table
    # cannot serve it there; a piece no move reaches is left out.
    path: list[np.ndarray] = [pieces[0]]
    line_of: list[np.ndarray] = [labels[0]]
    for piece, label in zip(pieces[1:], labels[1:], strict=True):
        found = None
        for trim in LINK_TRIMS:  # or from a little before the end to a little after the start
            if trim >= min(len(path[-1]), len(piece)) - 1:
                break
            link = _link(ik, path[-1][-1 - trim], piece[trim], standoff_ft, step_ft)
            if link is not None:
                found = trim, link
                break
        if found is None:
            skipped += float(np.linalg.norm(np.diff(piece, axis=0), axis=1).sum())
            continue
        trim, link = found
        if trim:
            cut = np.concatenate([path[-1][-1 - trim :], piece[: trim + 1]])
            skipped += float(np.linalg.norm(np.diff(cut, axis=0), axis=1).sum())
            path[-1], line_of[-1] = path[-1][:-trim], line_of[-1][:-trim]
        path += [link, piece[trim:]]
        line_of += [np.full(len(link), -1), label[trim:]]
    points = np.concatenate(path)
    line_of_point = np.concatenate(line_of)
    length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    coverage = _coverage(points, line_of_point, (x_min, x_max, y_min, y_max), pitch)
    model = ik.model
    q = gripper_down(ik, points)
    down = np.degrees(gripper_from_down_rad(model.chain_points(q)))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    duration = path_duration_s(
        s,
        q[:, _POSITIONING],
        v_max=np.asarray(model.independent_velocity_limits[:N_POSITIONING]),
        a_max=np.asarray(model.independent_acceleration_limits[:N_POSITIONING]),
        tcp_speed_ft_s=tcp_speed_ft_s,
        tcp_acceleration_ft_s2=tcp_acceleration_ft_s2,
    )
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
        duration_s=duration,
        coverage=coverage,
        skipped_ft=skipped,
        gripper_down_deg=(float(np.median(down)), float(down.max())),
    )


# ------------------------------------------------------------------ the gripper down

GRIPPER_RAMP_FT = 2.0
"""Over its first feet a sweep turns the gripper from the table's pose to straight down."""
_DOWN = np.array([0.0, 0.0, -1.0])
_POSITIONING = list(FIRST_JOINT_OF_INDEPENDENT[:N_POSITIONING])
_EXPAND = list(INDEPENDENT_OF_JOINT)
_GRIPPER = FIRST_JOINT_OF_INDEPENDENT[-1]


def _expand(q10: np.ndarray, gripper: np.ndarray) -> np.ndarray:
    return np.concatenate([q10, gripper], axis=-1)[..., _EXPAND]


def _axis(model: Model, q: np.ndarray) -> np.ndarray:
    points = model.chain_points(q)
    axis = points[..., -1, :] - points[..., -2, :]
    return axis / np.linalg.norm(axis, axis=-1, keepdims=True)


def _wanted_axes(model: Model, base: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """The gripper axes `(N, 3)` a turn aims at: from those of `base` `(N, 20)` towards
    straight down by `weight` `(N,)`."""
    wanted = (1.0 - weight[:, None]) * _axis(model, base) + weight[:, None] * _DOWN
    return wanted / np.maximum(np.linalg.norm(wanted, axis=1, keepdims=True), 1e-12)


def _turn_down(
    model: Model, points: np.ndarray, start: np.ndarray, wanted: np.ndarray, iterations: int
) -> np.ndarray:
    """Configurations `(N, 20)`, from `start` `(N, 20)`, that keep the TCP on `points`
    `(N, 3)` and turn the gripper's axis to `wanted` `(N, 3)` as far as the arm allows:
    task-priority IK (the position first, the gripper's axis in its null space), damped,
    joints held at their limits rather than pushed beyond, at most 0.05 rad per joint and
    step."""
    lo = model.independent_lower[:N_POSITIONING] + 1e-3
    hi = model.independent_upper[:N_POSITIONING] - 1e-3
    gripper = start[:, _GRIPPER, None]
    q = np.clip(start[:, _POSITIONING], lo, hi)
    n = len(points)
    for _ in range(iterations):
        q20 = _expand(q, gripper)
        tcp, Jp = tcp_and_jacobian(model.arm, q20)
        axis = _axis(model, q20)
        Jo = np.empty((n, 3, N_POSITIONING))
        for j in range(N_POSITIONING):
            nudged = q.copy()
            nudged[:, j] += 1e-6
            Jo[:, :, j] = (_axis(model, _expand(nudged, gripper)) - axis) / 1e-6
        e_p = (points - tcp)[:, :, None]
        e_o = (wanted - axis)[:, :, None]
        free = np.ones((n, N_POSITIONING))
        for _ in range(2):  # a joint at a limit that the step pushes beyond is held
            Jpf, Jof = Jp * free[:, None, :], Jo * free[:, None, :]
            Jp_inv = damped_pinv(Jpf, 0.02)
            dq1 = Jp_inv @ e_p
            null = np.eye(N_POSITIONING) - Jp_inv @ Jpf
            dq = (dq1 + null @ (damped_pinv(Jof @ null, 0.1) @ (e_o - Jof @ dq1)))[:, :, 0]
            dq *= free
            beyond = ((q <= lo + 1e-9) & (dq < 0)) | ((q >= hi - 1e-9) & (dq > 0))
            free *= ~beyond
        largest = np.abs(dq).max(axis=1, keepdims=True)
        q = np.clip(q + dq * np.minimum(1.0, 0.05 / np.maximum(largest, 1e-12)), lo, hi)
    return _expand(q, gripper)


def gripper_down(ik: TableIK, points_ft: np.ndarray, *, iterations: int = 40) -> np.ndarray:
    """Configurations `(N, 20)` for a sweep's points `(N, 3)` (each served by the table):
    the TCP exactly on each point, the gripper as near straight down as the arm allows.

    From the table's answers, turned over the first `GRIPPER_RAMP_FT` feet (the sweep
    starts in the table's pose, where its approach ends). Where the turned configuration
    is not legal (a link too near the waste or the contents, a limit), the turn is less
    there, and eased in and out over a ramp's length, so that the configurations stay
    continuous along the path; at worst a point keeps the table's answer.
    """
    points = np.asarray(points_ft, dtype=np.float64).reshape(-1, 3)
    base = np.asarray(ik.solve(points).q)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    weight = np.minimum(1.0, s / GRIPPER_RAMP_FT)
    model = ik.model
    for _ in range(4):
        wanted = _wanted_axes(model, base, weight)
        q = _turn_down(model, points, base, wanted, iterations)
        bad = ~_usable(model, points, q) & (weight > 0)
        if not bad.any():
            break
        weight = _eased(np.where(bad, weight * 0.5 - 0.05, weight).clip(0.0, 1.0), s)
    q = np.where(bad[:, None], base, q)
    return _continued(model, points, q, wanted, s)


def _usable(model: Model, points: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Per configuration: its TCP on its point (to a thousandth of an inch), and legal."""
    exact = np.linalg.norm(model.tcp(q) - points, axis=-1) <= 1e-3 / 12.0
    return exact & model.is_legal(q)


JUMP_DEG_PER_FT = 60.0
"""A joint turning faster than this along a sweep's path is a jump between arm shapes."""
_REPAIRS = 400


def _continued(
    model: Model, points: np.ndarray, q: np.ndarray, wanted: np.ndarray, s: np.ndarray
) -> np.ndarray:
    """`q` with its jumps between arm shapes (each point was turned on its own) repaired:
    from the point before a jump, the next points are turned one by one, each from the
    one before, as long as that keeps them usable and close; a jump that cannot be
    repaired stays (the follower bridges it within the limits)."""
    q = q.copy()
    ds = np.maximum(np.diff(s), 1e-9)
    limit = math.radians(JUMP_DEG_PER_FT)
    budget, start = _REPAIRS, 1
    while budget > 0:
        steps = np.abs(np.diff(q, axis=0)).max(axis=1) / ds
        jumps = np.flatnonzero(steps[start - 1 :] > limit) + start
        if not jumps.size:
            break
        i = int(jumps[0])
        turned = _turn_down(model, points[i : i + 1], q[i - 1 : i], wanted[i : i + 1], 15)
        budget -= 1
        step = float(np.abs(turned[0] - q[i - 1]).max()) / ds[i - 1]
        if _usable(model, points[i : i + 1], turned)[0] and step <= limit:
            q[i] = turned[0]
            start = i  # march on: the next point may now be the jump
        else:
            start = i + 1  # this jump stays
    return q


def _eased(weight: np.ndarray, s: np.ndarray) -> np.ndarray:
    """`weight` along the path, lowered so that it changes by at most 1 per ramp length."""
    out = weight.copy()
    for order in (range(1, len(s)), range(len(s) - 2, -1, -1)):
        for i in order:
            j = i - 1 if order.step == 1 else i + 1
            out[i] = min(out[i], out[j] + abs(s[i] - s[j]) / GRIPPER_RAMP_FT)
    return out


LINK_LIFTS_FT = (0.0, 1.0, 2.0, 4.0)
"""How high a move between two lines may rise above the standoff where the table cannot
serve it lower."""
LINK_TRIMS = (0, 1, 2, 4, 8, 16)
"""Points left out at a line's end and the next one's start, where no move links them."""


def _link(
    ik: TableIK, a: np.ndarray, b: np.ndarray, standoff_ft: float, step_ft: float
) -> np.ndarray | None:
    """The points between a line's end `a` and the next one's start `b` (both excluded):
    at the standoff over the surface, or lifted (up, across, down) by the least of
    `LINK_LIFTS_FT` that the table serves all along; None if none does."""
    waste = ik.model.tank.waste
    for lift in LINK_LIFTS_FT:
        up = np.array([0.0, 0.0, lift])
        corners = [a, a + up, b + up, b] if lift else [a, b]
        pieces = []
        for p, q in itertools.pairwise(corners):
            n = max(2, math.ceil(float(np.linalg.norm(q - p)) / step_ft) + 1)
            pieces.append(p + np.linspace(0.0, 1.0, n)[1:, None] * (q - p))
        link = np.concatenate(pieces)[:-1]
        floor = surface_height(waste, link[:, 0], link[:, 1]) + standoff_ft
        link[:, 2] = np.maximum(link[:, 2], floor) if lift else floor
        if not len(link) or bool(np.all(ik.solve(link).ok)):
            return link
    return None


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
