"""TCP paths through the table's workspace, with their configurations and a time scaling.

A path runs from where the arm is to a target. Its geometry is piecewise straight in
cylindrical coordinates (r, z, phi): one straight piece by default; when that would leave
the table's reached cells, the shortest route over the grid's reached nodes (edges between
reached corners of a cell stay inside the cell's reached hull), smoothed by cutting every
corner whose shortcut stays inside. The azimuth phi runs linearly from the start's to the
target's within [-180, 180] deg, so the mast never crosses the stop: it goes round.

Positions along a path are `s`, feet of TCP travel. `point_at(s)` is exactly on the
geometry; `q_at(s)` is the table IK of that point (refined), so both are continuous and
cost one batched IK query. When the start configuration is not the table's own answer for
its TCP (after teleop), the difference is blended out over the first feet: the IK's
reference is offset by it, fading smoothly to zero, so q_at(0) is the start configuration
and the TCP still follows the path. A start outside the reached cells first moves in
joint space to the IK of the nearest reachable point.

`time_scale(path, model)` finds the fastest progress `s(t)` that keeps every joint within
its velocity and acceleration limits and the TCP within its speed limit (forward-backward
passes over samples of the path, the classic time-optimal path parameterisation).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from emma.arm._kernels import jit
from emma.arm.clearance import contents_distance, tank_clearances
from emma.arm.kinematics import damped_pinv, tcp_and_jacobian
from emma.arm.model import Model
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT, INDEPENDENT_OF_JOINT, N_JOINTS, N_POSITIONING
from emma.errors import ConfigurationError, ShapeError
from emma.ik.table_ik import TableIK
from emma.tables.grid import tank_margin_ft
from emma.validate import as_angles, as_points

DEFAULT_TCP_SPEED_FT_S = 0.75
"""The TCP speed limit of robotic mode (SPEC section 8)."""

_POSITIONING = list(FIRST_JOINT_OF_INDEPENDENT[:N_POSITIONING])
_ARC_SAMPLE_FT = 0.02  # arc-length table resolution (ft); the s -> t map is linear between
_CHECK_CELLS = 1.0 / 16.0  # segment membership checks every 1/16 of the grid spacing
_REPLANS = 8  # plans round cells where the arm came too near the tank's contents


# ------------------------------------------------------------------ geometry


def to_cylindrical(points: np.ndarray) -> np.ndarray:
    """World points `(..., 3)` -> (r, z, phi) `(..., 3)` (ft, ft, rad in (-pi, pi])."""
    p = as_points(points)
    return np.stack(
        [np.hypot(p[..., 0], p[..., 1]), p[..., 2], np.arctan2(p[..., 1], p[..., 0])], -1
    )


def from_cylindrical(rzphi: np.ndarray) -> np.ndarray:
    """(r, z, phi) `(..., 3)` -> world points `(..., 3)` (ft)."""
    r, z, phi = rzphi[..., 0], rzphi[..., 1], rzphi[..., 2]
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def _blend(s: np.ndarray, length_ft: float) -> np.ndarray:
    """Smooth weight from 1 at s = 0 to 0 at s >= length_ft (C1: zero slope at both ends)."""
    if length_ft <= 0:
        return np.where(s <= 0, 1.0, 0.0)
    x = np.clip(s / length_ft, 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * x))


@dataclass(frozen=True, eq=False)
class Path:
    """A planned TCP path with its configurations (feet, radians; `s` in feet of travel).

    knots: `(K, 3)` (r, z, phi) corners of the piecewise-straight geometry (K >= 2).
    target_ft: `(3,)` the requested target; end_ft: `(3,)` where the path ends (the
    nearest reachable point when the target is out of the workspace).
    reaches_target: end_ft is the target. routed: the straight path left the reached
    cells and the path goes round. entry_ft: feet at the start moved in joint space from
    a start outside the reached cells (0 when the start is inside). blend_ft: feet over
    which a start configuration that differs from the table's answer is blended out.
    waypoints_s `(M,)`, waypoints_ft `(M, 3)`, waypoints_q `(M, 20)`: samples of the path.
    max_error_ft: largest TCP error of the waypoints' configurations after the entry.
    min_tank_clearance_ft: smallest clearance of the waypoints' configurations from the
    tank and its contents (the limiter enforces it in between).
    """

    ik: TableIK
    start_q: np.ndarray
    knots: np.ndarray
    target_ft: np.ndarray
    end_ft: np.ndarray
    reaches_target: bool
    routed: bool
    entry_ft: float
    blend_ft: float
    offset_q10: np.ndarray
    entry_q: np.ndarray
    arc_s: np.ndarray
    arc_t: np.ndarray
    waypoints_s: np.ndarray
    waypoints_ft: np.ndarray
    waypoints_q: np.ndarray
    max_error_ft: float
    min_tank_clearance_ft: float = math.inf

    @property
    def length_ft(self) -> float:
        """Length of the path (ft of TCP travel)."""
        return float(self.arc_s[-1])

    def cylindrical_at(self, s: np.ndarray | float) -> np.ndarray:
        """(r, z, phi) `(..., 3)` at positions `s` `(...)` (ft, clipped to [0, length])."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length_ft)
        t = np.interp(s, self.arc_s, self.arc_t)
        piece = np.minimum(t.astype(np.int64), len(self.knots) - 2)
        local = (t - piece)[..., None]
        return self.knots[piece] + local * (self.knots[piece + 1] - self.knots[piece])

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        """TCP points `(..., 3)` (ft, world) at positions `s` `(...)` (ft)."""
        return from_cylindrical(self.cylindrical_at(s))

    def q_at(self, s: np.ndarray | float) -> np.ndarray:
        """Configurations `(..., 20)` (rad) at positions `s` `(...)` (ft).

        Continuous in s; q_at(0) is the start configuration. The jaws keep their opening.
        """
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length_ft)
        rzphi = self.cylindrical_at(s)
        weight = _blend(s - self.entry_ft, self.blend_ft)[..., None]
        result = self.ik.solve(
            from_cylindrical(rzphi),
            mast=rzphi[..., 2] if self.ik.is_plane else None,
            offset_q10=weight * self.offset_q10,
        )
        q = result.q.copy()
        if self.entry_ft > 0:
            inside = s < self.entry_ft
            if np.any(inside):
                f = (s / self.entry_ft)[..., None]
                entry = (1.0 - f) * self.start_q + f * self.entry_q
                q = np.where(inside[..., None], entry, q)
        q[..., _FIRST_JAW:] = self.start_q[_FIRST_JAW:]
        return q


_FIRST_JAW = 18
"""The jaws' joints (18, 19): a path keeps their opening."""

# ------------------------------------------------------------------ planning


class _Rules(NamedTuple):
    """Where a path may run: in the reached cells, and off the table's seams.

    step: sampling of segment checks (ft, grid coordinates); seam_rad: the largest joint
    range over a cell's corners that the path may cross (cells beyond it interpolate
    between different arm shapes); exempt: cells a path cannot avoid (its ends' cells).
    """

    ik: TableIK
    step: float
    seam_rad: float
    exempt: frozenset[int]
    blocked: frozenset[int] = frozenset()
    """Cells where a planned configuration came out illegal (the arm, not the TCP, near the
    contents): the next plan goes round them."""

    def usable(self, coords: np.ndarray) -> np.ndarray:
        """Per grid coordinate `(n, d)`: inside the reached cells, off the seams and, for a
        volume table in a tank with contents, clear of them by the TCP's margin."""
        ik = self.ik
        inside = ik.contains_grid(coords) & _clear_of_contents(ik, coords)
        if self.blocked:
            inside &= ~np.isin(ik.cell_index(coords), list(self.blocked))
        if not math.isfinite(self.seam_rad):
            return inside
        cells = ik.cell_index(coords)
        smooth = ik.cell_spreads[cells] <= self.seam_rad
        for cell in self.exempt:
            smooth |= cells == cell
        return np.asarray(inside & smooth)

    def segment(self, a: np.ndarray, b: np.ndarray, *, seams: bool = True) -> bool:
        """Whether the straight segment a -> b (grid coordinates) is usable; for a volume
        table the segment is the one the path runs: straight in (r, z, phi)."""
        ik = self.ik
        n = max(2, math.ceil(float(np.linalg.norm(b - a)) / self.step) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        if ik.is_plane:
            samples = a + t * (b - a)
        else:
            ca, cb = to_cylindrical(a), to_cylindrical(b)
            cb[2] = ca[2] + math.remainder(cb[2] - ca[2], 2.0 * math.pi)
            samples = ik.grid_coordinates(from_cylindrical(ca + t * (cb - ca)))
        if seams:
            return bool(self.usable(samples).all())
        return bool((ik.contains_grid(samples) & _clear_of_contents(ik, samples)).all())


def _clear_of_contents(ik: TableIK, coords: np.ndarray) -> np.ndarray:
    """Per grid coordinate `(n, d)`: the TCP there keeps its margin from the tank's contents
    (objects, waste). Always true for a plane table (a symmetric tank) or an empty tank."""
    tank = ik.model.tank
    if ik.is_plane or tank.is_empty:
        return np.ones(len(coords), dtype=bool)
    margin = tank_margin_ft(ik.model)
    return np.asarray(contents_distance(tank, coords, limit_ft=margin + 1.0) >= margin)


_GRAPHS: dict[tuple[int, float, frozenset[int]], tuple[TableIK, tuple[np.ndarray, ...]]] = {}


def _grid_graph(rules: _Rules) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`_build_graph`, kept for the next plans with the same table and rules (a volume
    table's graph takes about a second to build)."""
    key = (id(rules.ik), rules.seam_rad, rules.blocked)
    entry = _GRAPHS.get(key)
    if entry is not None and entry[0] is rules.ik:
        edges, lengths, coordinates = entry[1]
        return edges, lengths, coordinates
    graph = _build_graph(rules)
    if len(_GRAPHS) >= 16:
        _GRAPHS.pop(next(iter(_GRAPHS)))
    _GRAPHS[key] = (rules.ik, graph)
    return graph


def _build_graph(rules: _Rules) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges between the reached corners of every cell: (pairs (E, 2), lengths (E,),
    node coordinates (nodes, d)). The hull of a cell's reached corners is convex, so
    each such edge stays in the reached cells. Off the seams: an edge of the grid only
    when its two nodes' joints are within seam_rad, a diagonal only in a cell whose
    corners are."""
    ik = rules.ik
    grid = ik.table.grid
    d = grid.ndim
    coordinates = grid.coordinates.reshape(-1, d)
    reached = ik.table.reached.reshape(-1)
    q10 = ik.table.q10.reshape(-1, N_POSITIONING)
    joints = slice(1, None) if ik.is_plane else slice(None)
    node_index = np.arange(grid.size).reshape(grid.shape)
    lo = node_index[tuple(slice(0, -1) for _ in range(d))].reshape(-1)
    strides = np.array([math.prod(grid.shape[a + 1 :]) for a in range(d)])
    unit = np.array([[(k >> a) & 1 for a in range(d)] for k in range(2**d)])
    cell_nodes = lo[:, None] + (unit @ strides)[None, :]  # (cells, 2^d)
    centres = coordinates[lo] + 0.5 * np.array(grid.spacing_ft)
    smooth_cell = ik.cell_spread(centres) <= rules.seam_rad
    open_cell = ~np.isin(ik.cell_index(centres), list(rules.blocked))

    def rule(i: int, j: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if np.abs(unit[i] - unit[j]).sum() == 1:  # an edge of the grid
            steps = np.abs(q10[a, joints] - q10[b, joints]).max(axis=1)
            return open_cell & (steps <= rules.seam_rad)
        return open_cell & smooth_cell

    edges = _corner_edges(cell_nodes, unit, reached, rule)
    if not ik.is_plane and not ik.model.tank.is_empty:
        blocked = _blocked_edges(ik, cell_nodes, unit, reached, coordinates)
        edges = edges[~np.isin(edges[:, 0] * grid.size + edges[:, 1], blocked)]
    lengths = np.linalg.norm(coordinates[edges[:, 1]] - coordinates[edges[:, 0]], axis=1)
    return edges, lengths, coordinates


def _corner_edges(
    cell_nodes: np.ndarray,
    unit: np.ndarray,
    reached: np.ndarray,
    rule: Callable[[int, int, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Unique node pairs `(E, 2)` between reached corners of each cell `(cells, 2^d)`
    (corners i < j, in the order of `unit`), kept where `rule(i, j, a, b)` also holds."""
    pairs = []
    for i in range(len(unit)):
        for j in range(i + 1, len(unit)):
            a, b = cell_nodes[:, i], cell_nodes[:, j]
            keep = reached[a] & reached[b]
            if rule is not None:
                keep &= rule(i, j, a, b)
            pairs.append(np.stack([a[keep], b[keep]], axis=1))
    both = np.concatenate(pairs).astype(np.int64)
    # One integer per pair, so that the sort is numpy's plain one: `np.unique(axis=0)`
    # sorts rows as opaque records, slowly and holding the interpreter all along (the
    # largest stall of a sweep's planning in the example world). Same pairs, same order.
    base = int(both.max(initial=0)) + 1
    keys = np.unique(both[:, 0] * base + both[:, 1])
    return np.stack([keys // base, keys % base], axis=1)


_EDGE_STEP_FT = 0.25
"""Sampling of graph edges against the contents: finer than the thinnest object's keep-out
zone (its diameter plus twice the TCP's margin, 1.4 ft for a 0.5-ft tree)."""

_BLOCKED: dict[int, tuple[TableIK, np.ndarray]] = {}


def _blocked_edges(
    ik: TableIK,
    cell_nodes: np.ndarray,
    unit: np.ndarray,
    reached: np.ndarray,
    coordinates: np.ndarray,
) -> np.ndarray:
    """Sorted codes (a * nodes + b, a < b) of the edges between reached corners of a cell
    of a volume table that pass the tank's contents closer than the TCP's margin (two
    reached nodes can lie either side of a thin pipe). Computed once per table IK."""
    entry = _BLOCKED.get(id(ik))
    if entry is not None and entry[0] is ik:
        return entry[1]
    edges = _corner_edges(cell_nodes, unit, reached)
    pa, pb = coordinates[edges[:, 0]], coordinates[edges[:, 1]]
    n = max(2, math.ceil(float(np.linalg.norm(pb - pa, axis=1).max()) / _EDGE_STEP_FT) + 1)
    t = np.linspace(0.0, 1.0, n)[None, :, None]
    samples = (pa[:, None, :] + t * (pb - pa)[:, None, :]).reshape(-1, 3)
    clear = _clear_of_contents(ik, samples).reshape(len(edges), n).all(axis=1)
    blocked = np.sort(edges[~clear, 0] * len(coordinates) + edges[~clear, 1])
    if len(_BLOCKED) > 8:
        _BLOCKED.clear()
    _BLOCKED[id(ik)] = (ik, blocked)
    return blocked


def _cell_corners(ik: TableIK, c: np.ndarray) -> np.ndarray:
    """Flat indices of the reached corners of the cell holding grid point c `(d,)`."""
    grid = ik.table.grid
    index = []
    for a, axis in enumerate(grid.axes):
        k = int(np.clip(np.searchsorted(axis, c[a], side="right") - 1, 0, axis.size - 2))
        index.append((k, k + 1))
    corners = []
    for offsets in np.ndindex(*(2,) * grid.ndim):
        node = tuple(index[a][o] for a, o in enumerate(offsets))
        if ik.table.reached[node]:
            corners.append(int(np.ravel_multi_index(node, grid.shape)))
    return np.array(corners, dtype=np.int64)


def _route(rules: _Rules, start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, bool]:
    """Grid-coordinate corners `(K, d)` of a path from start to end through reached cells.

    Both ends must be inside. Returns (corners, found); when no route exists (the reached
    region is in pieces) the route ends at the reached node nearest `end` that `start`
    can reach, and found is False.
    """
    edges, lengths, coordinates = _grid_graph(rules)
    ik = rules.ik
    n = len(coordinates)
    source, sink = n, n + 1
    extra_pairs, extra_lengths = [], []
    for vertex, point in ((source, start), (sink, end)):
        corners = _cell_corners(ik, point)
        extra_pairs.append(np.stack([np.full(len(corners), vertex), corners], axis=1))
        extra_lengths.append(np.linalg.norm(coordinates[corners] - point, axis=1))
    all_pairs = np.concatenate([edges, *extra_pairs])
    all_lengths = np.concatenate([lengths, *extra_lengths]) + 1e-12  # 0 would mean no edge
    graph = coo_matrix((all_lengths, (all_pairs[:, 0], all_pairs[:, 1])), shape=(n + 2, n + 2))
    distance, previous = dijkstra(
        graph.tocsr(), directed=False, indices=source, return_predecessors=True
    )
    points = np.concatenate([coordinates, start[None], end[None]])
    found = bool(np.isfinite(distance[sink]))
    last = sink
    if not found:
        reachable = np.flatnonzero(np.isfinite(distance[:n]))
        last = int(reachable[np.argmin(np.linalg.norm(coordinates[reachable] - end, axis=1))])
    chain = [last]
    while chain[-1] != source:
        chain.append(int(previous[chain[-1]]))
    return points[chain[::-1]], found


def _pull_string(rules: _Rules, corners: np.ndarray) -> np.ndarray:
    """Cut corners: from each kept corner, go straight to the last of the following ones
    that it sees along usable cells (the route's own edges are usable)."""
    kept = [0]
    i = 0
    while i < len(corners) - 1:
        j = i + 1
        while j + 1 < len(corners) and rules.segment(corners[i], corners[j + 1]):
            j += 1
        kept.append(j)
        i = j
    return corners[kept]


def _plan_corners(
    rules: _Rules, start: np.ndarray, end: np.ndarray
) -> tuple[np.ndarray, bool, bool]:
    """Grid-coordinate corners from start to end (both inside): straight when usable,
    else the shortest usable route, else the shortest route through reached cells.
    Returns (corners, routed, found)."""
    if rules.segment(start, end):
        return np.stack([start, end]), False, True
    route, found = _route(rules, start, end)
    if not found and math.isfinite(rules.seam_rad):
        # No way round the seams: cross them (the path's max_error_ft tells).
        rules = rules._replace(seam_rad=math.inf)
        if rules.segment(start, end):
            return np.stack([start, end]), False, True
        route, found = _route(rules, start, end)
    return _pull_string(rules, route), True, found


def _arc_table(knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length s (ft) against the knot parameter t (piece index + local fraction)."""
    ts, ss = [np.zeros(1)], [np.zeros(1)]
    total = 0.0
    for k in range(len(knots) - 1):
        a, b = knots[k], knots[k + 1]
        r_max = max(abs(a[0]), abs(b[0]))
        rough = math.hypot(b[0] - a[0], b[1] - a[1]) + r_max * abs(b[2] - a[2])
        n = max(8, math.ceil(rough / _ARC_SAMPLE_FT))
        t = np.linspace(0.0, 1.0, n + 1)
        points = from_cylindrical(a + t[:, None] * (b - a))
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        ts.append(k + t[1:])
        ss.append(total + np.cumsum(steps))
        total += float(steps.sum())
    return np.concatenate(ss), np.concatenate(ts)


def _azimuth_near(phi: float, reference: float) -> float:
    """phi shifted by whole turns to within half a turn of `reference`, clipped to +-pi."""
    shifted = reference + math.remainder(phi - reference, 2.0 * math.pi)
    return min(max(shifted, -math.pi), math.pi)


def plan_path(
    ik: TableIK,
    start_q: np.ndarray,
    target_ft: np.ndarray,
    *,
    waypoint_spacing_ft: float = 0.25,
    blend_ft: float = 2.0,
    seam_deg: float = 20.0,
) -> Path:
    """Plan a path from configuration `start_q` `(20,)` (rad) to the world target `(3,)` (ft).

    Straight in (r, z, phi) when that stays in the reached cells, else routed through
    them; a target beyond the cells that the table IK answers (`IKResult.extrapolated`) by
    a last leg straight from their nearest point; to the nearest point of the cells when
    the target is out of the workspace (or that leg is not answered all along).
    waypoint_spacing_ft: spacing of the waypoint samples; blend_ft: distance over which a
    start configuration other than the table's answer is blended out; seam_deg: cells
    whose corners differ by more than this in one joint (a seam between arm shapes, where
    interpolation is far off) are avoided when a way round exists (inf: never).
    Raises `ShapeError` / `NonFiniteError` for bad input.
    """
    q0 = as_angles(start_q, (N_JOINTS,), "start_q")
    if q0.shape != (N_JOINTS,):
        raise ShapeError(f"start_q must have shape (20,); got {q0.shape}")
    target = as_points(target_ft, "target_ft")
    if target.shape != (3,):
        raise ShapeError(f"target_ft must have shape (3,); got {target.shape}")
    if not (waypoint_spacing_ft > 0 and blend_ft >= 0):
        raise ConfigurationError("waypoint_spacing_ft must be > 0 and blend_ft >= 0")
    model = ik.model
    p0 = model.tcp(q0)
    grid_step = min(ik.table.grid.spacing_ft) * _CHECK_CELLS

    start_c = ik.grid_coordinates(p0)
    entry_c = ik.nearest_grid(start_c)
    entry_ft = float(np.linalg.norm(entry_c - start_c))
    end_c = ik.nearest_grid(ik.grid_coordinates(target))
    reaches = bool(np.allclose(end_c, ik.grid_coordinates(target), atol=1e-9, rtol=0.0))
    ends = ik.cell_index(np.stack([entry_c, end_c]))
    exempt = frozenset(int(c) for c in ends)
    rules = _Rules(ik, grid_step, math.radians(seam_deg), exempt)
    beyond = _beyond_cells(ik, target, reaches)
    path = _plan_once(ik, rules, q0, target, p0, start_c, entry_c, end_c, entry_ft, reaches,
                      blend_ft, waypoint_spacing_ft, beyond)  # fmt: skip
    if beyond is not None and not _last_leg_holds(path, math.radians(LEG_JUMP_DEG)):
        # The last leg, from the reached cells to the target, crosses what no continuation
        # reaches, or a jump between arm shapes: end at the cells' nearest point instead.
        beyond = None
        path = _plan_once(ik, rules, q0, target, p0, start_c, entry_c, end_c, entry_ft,
                          reaches, blend_ft, waypoint_spacing_ft)  # fmt: skip
    if ik.is_plane or model.tank.is_empty:
        return path
    # Lazy checking (as lazy PRM): the route keeps the TCP off the contents; where the arm's
    # other links come too near them, block those cells and plan again round them.
    for _ in range(_REPLANS):
        clearance = tank_clearances(model, model.chain_points(path.waypoints_q))
        bad = (clearance < model.arm.tank_clearance_ft) & (path.waypoints_s >= path.entry_ft)
        if not bad.any():
            break
        new_cells = _cells_touching(ik, ik.grid_coordinates(path.waypoints_ft[bad]))
        new_cells = new_cells - exempt - rules.blocked
        if not new_cells:
            break  # only in the cells of the path's ends: nothing to go round
        rules = rules._replace(blocked=rules.blocked | new_cells)
        path = _plan_once(ik, rules, q0, target, p0, start_c, entry_c, end_c, entry_ft,
                          reaches, blend_ft, waypoint_spacing_ft, beyond)  # fmt: skip
    return path


def _beyond_cells(ik: TableIK, target: np.ndarray, inside: bool) -> np.ndarray | None:
    """The grid coordinates of a target beyond the reached cells that the table IK answers
    by continuation (`IKResult.extrapolated`), else None: the path's last leg goes
    straight from the cells' nearest point to it."""
    if inside:
        return None
    answer = ik.solve(target)
    if not (bool(answer.ok) and bool(answer.extrapolated)):
        return None
    return np.asarray(ik.grid_coordinates(target), dtype=np.float64)


LEG_JUMP_DEG = 5.0
"""A path's last leg beyond the reached cells may turn a joint by at most this between
waypoints (deg; where the search, not the continuation, answers, the answer can jump)."""


def _last_leg_holds(path: Path, jump_rad: float) -> bool:
    """The path's last leg (beyond the reached cells) keeps the TCP within the IK's
    tolerance and turns no joint by more than jump_rad between waypoints."""
    if path.max_error_ft > path.ik.tolerance_ft:
        return False
    leg_s = float(np.interp(len(path.knots) - 2, path.arc_t, path.arc_s))
    q = path.waypoints_q[path.waypoints_s >= leg_s - 1e-9]
    return len(q) < 2 or float(np.abs(np.diff(q, axis=0)).max()) <= jump_rad


def _cells_touching(ik: TableIK, coords: np.ndarray) -> set[int]:
    """Every cell that holds or touches one of the grid coordinates `(n, d)` (a point on a
    face or an edge of the grid belongs to all the cells around it)."""
    step = 1e-6 * np.asarray(ik.table.grid.spacing_ft)
    cells: set[int] = set()
    for signs in np.ndindex(*(2,) * coords.shape[-1]):
        offset = np.where(np.array(signs) == 1, step, -step)
        cells.update(int(c) for c in ik.cell_index(coords + offset))
    return cells


def _plan_once(
    ik: TableIK,
    rules: _Rules,
    q0: np.ndarray,
    target: np.ndarray,
    p0: np.ndarray,
    start_c: np.ndarray,
    entry_c: np.ndarray,
    end_c: np.ndarray,
    entry_ft: float,
    reaches: bool,
    blend_ft: float,
    waypoint_spacing_ft: float,
    beyond_c: np.ndarray | None = None,
) -> Path:
    """One plan of `plan_path` under `rules` (beyond_c: `_beyond_cells`)."""
    corners, routed, found = _plan_corners(rules, entry_c, end_c)
    reaches = reaches and found
    if beyond_c is not None and found:
        corners = np.concatenate([corners, beyond_c[None]])
        reaches = True
    if entry_ft > 0:
        corners = np.concatenate([start_c[None], corners])

    phi0 = _azimuth_near(math.atan2(p0[1], p0[0]), float(q0[0]))
    phi1 = math.atan2(target[1], target[0])
    knots = _knots(ik, corners, phi0, phi1)
    arc_s, arc_t = _arc_table(knots)
    end_ft = from_cylindrical(knots[-1])

    # The offset that makes the IK's answer at the start (or entry) the start configuration.
    entry_point = from_cylindrical(knots[1] if entry_ft > 0 else knots[0])
    mast = float(knots[1 if entry_ft > 0 else 0][2])
    first = ik.solve(entry_point, mast=np.array(mast) if ik.is_plane else None)
    offset = np.zeros(N_POSITIONING)
    entry_q = first.q.copy()
    if entry_ft == 0:
        offset = q0[_POSITIONING] - first.raw_q[_POSITIONING]
    entry_q[18:] = q0[18:]

    path = Path(
        ik=ik,
        start_q=_readonly(q0.copy()),
        knots=_readonly(knots),
        target_ft=_readonly(target.copy()),
        end_ft=_readonly(end_ft),
        reaches_target=reaches,
        routed=routed,
        entry_ft=_entry_length(arc_s, arc_t) if entry_ft > 0 else 0.0,
        blend_ft=float(min(blend_ft, arc_s[-1])),
        offset_q10=_readonly(offset),
        entry_q=_readonly(entry_q),
        arc_s=_readonly(arc_s),
        arc_t=_readonly(arc_t),
        waypoints_s=np.empty(0),
        waypoints_ft=np.empty((0, 3)),
        waypoints_q=np.empty((0, N_JOINTS)),
        max_error_ft=0.0,
    )
    return _with_waypoints(path, waypoint_spacing_ft)


def _entry_length(arc_s: np.ndarray, arc_t: np.ndarray) -> float:
    """Arc length of the first piece (the entry from outside the reached cells)."""
    return float(np.interp(1.0, arc_t, arc_s))


def _knots(ik: TableIK, corners: np.ndarray, phi0: float, phi1: float) -> np.ndarray:
    """(r, z, phi) knots from grid-coordinate corners `(K, d)`, phi linear in the route
    length from phi0 to phi1 (both within [-pi, pi], so the mast never crosses the stop)."""
    if not ik.is_plane:
        # A volume table's corners are world points: their own azimuths, unwrapped.
        rzphi = to_cylindrical(corners)
        rzphi[:, 2] = np.unwrap(rzphi[:, 2])
        rzphi[:, 2] += phi0 - rzphi[0, 2]
        rzphi[-1, 2] = phi1 if len(rzphi) > 1 else phi0
        return rzphi
    rz = corners
    legs = np.linalg.norm(np.diff(rz, axis=0), axis=1)
    total = float(legs.sum())
    fraction = np.concatenate([[0.0], np.cumsum(legs)]) / total if total > 0 else None
    if fraction is None:
        fraction = np.linspace(0.0, 1.0, len(rz))
    phi = phi0 + fraction * (phi1 - phi0)
    return np.column_stack([rz, phi])


def _with_waypoints(path: Path, spacing_ft: float) -> Path:
    """The path with its waypoint samples (every `spacing_ft` and at every knot)."""
    length = path.length_ft
    n = max(2, math.ceil(length / spacing_ft) + 1)
    knot_s = np.interp(np.arange(len(path.knots)), path.arc_t, path.arc_s)
    s = np.unique(np.concatenate([np.linspace(0.0, length, n), knot_s]))
    points = path.point_at(s)
    q = path.q_at(s)
    after_entry = s >= path.entry_ft
    model = path.ik.model
    error = np.linalg.norm(model.tcp(q) - points, axis=-1)
    max_error = float(error[after_entry].max()) if after_entry.any() else 0.0
    clearance = float(tank_clearances(model, model.chain_points(q)).min())
    return Path(
        **{
            **{f: getattr(path, f) for f in path.__dataclass_fields__},
            "waypoints_s": _readonly(s),
            "waypoints_ft": _readonly(points),
            "waypoints_q": _readonly(q),
            "max_error_ft": max_error,
            "min_tank_clearance_ft": clearance,
        }
    )


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.asarray(array, dtype=np.float64)
    array.flags.writeable = False
    return array


# ------------------------------------------------------------------ given paths


class PolylinePath:
    """A TCP path given point by point (a task's: a sweep's raster), straight between the
    points, the arm's configuration the table IK's answer at every position.

    ik: the table IK; points_ft `(N, 2+, 3)` ft, each served by the table (refused
    otherwise: `ConfigurationError`); start_q `(20,)`: whose jaw opening it keeps. The
    follower's interface: `length_ft`, `point_at`, `q_at`, `waypoints_*`, the largest IK
    error and the smallest tank clearance of the waypoints.
    """

    def __init__(
        self,
        ik: TableIK,
        points_ft: np.ndarray,
        start_q: np.ndarray,
        *,
        turn: Callable[[TableIK, np.ndarray], np.ndarray] | None = None,
    ) -> None:
        points = np.asarray(as_points(points_ft, "points_ft"), dtype=np.float64).reshape(-1, 3)
        step = np.linalg.norm(np.diff(points, axis=0), axis=1)
        points = points[np.concatenate([[True], step > 1e-9])]
        if len(points) < 2:
            raise ConfigurationError("a path needs at least two distinct points")
        answer = ik.solve(points)
        if not bool(np.all(answer.ok)):
            k = int(np.argmin(answer.ok))
            raise ConfigurationError(
                f"point {k} of the path, {np.round(points[k], 3).tolist()} ft, is refused by "
                f"the table IK ({answer.reason[k]})"
            )
        self.ik = ik
        self._jaws = np.asarray(start_q, dtype=np.float64)[_FIRST_JAW:].copy()
        self.arc_s = _readonly(
            np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        )
        self.waypoints_s = self.arc_s
        self.waypoints_ft = _readonly(points)
        self._turned = turn is not None
        q = self._with_jaws(np.asarray(answer.q) if turn is None else turn(ik, points))
        self.max_error_ft = float(
            np.max(np.linalg.norm(ik.model.tcp(q) - points, axis=1))
            if turn
            else np.max(answer.error_ft)
        )
        # (Before it is made read-only: the kernels are compiled for writable arrays.)
        chains = ik.model.chain_points(q)
        self.min_tank_clearance_ft = float(np.min(tank_clearances(ik.model, chains)))
        self.waypoints_q = _readonly(q)

    @property
    def length_ft(self) -> float:
        return float(self.arc_s[-1])

    def _with_jaws(self, q: np.ndarray) -> np.ndarray:
        q = np.array(q, dtype=np.float64)
        q[..., _FIRST_JAW:] = self._jaws
        return q

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length_ft)
        return np.stack(
            [np.interp(s, self.arc_s, self.waypoints_ft[:, k]) for k in range(3)], axis=-1
        )

    def q_at(self, s: np.ndarray | float) -> np.ndarray:
        points = self.point_at(s)
        flat_points = points.reshape(-1, 3)
        if not self._turned:
            flat = np.asarray(self.ik.solve(flat_points).q)
        else:
            # Between the waypoints' configurations, then onto the path (the TCP exact).
            at = np.clip(np.asarray(s, dtype=np.float64).reshape(-1), 0.0, self.length_ft)
            k = np.clip(np.searchsorted(self.arc_s, at, side="right") - 1, 0, len(self.arc_s) - 2)
            f = ((at - self.arc_s[k]) / (self.arc_s[k + 1] - self.arc_s[k]))[:, None]
            q = (1.0 - f) * self.waypoints_q[k] + f * self.waypoints_q[k + 1]
            flat = onto_points(self.ik.model, q, flat_points)
        return self._with_jaws(flat.reshape(*points.shape[:-1], N_JOINTS))


class FollowedPath(Protocol):
    """What the path follower follows (`Path`, `PolylinePath`, `JoinedPath`)."""

    waypoints_s: np.ndarray
    waypoints_ft: np.ndarray
    waypoints_q: np.ndarray
    max_error_ft: float
    min_tank_clearance_ft: float

    @property
    def length_ft(self) -> float: ...

    def point_at(self, s: np.ndarray | float) -> np.ndarray: ...

    def q_at(self, s: np.ndarray | float) -> np.ndarray: ...


def onto_points(model: Model, q: np.ndarray, points: np.ndarray, steps: int = 2) -> np.ndarray:
    """`q` `(N, 20)` moved (damped least squares on the 10 positioning joints, couplings
    kept) so that the TCP lands on `points` `(N, 3)`: a few steps from nearby."""
    independent = list(FIRST_JOINT_OF_INDEPENDENT)
    expand = list(INDEPENDENT_OF_JOINT)
    q11 = np.array(q[:, independent], dtype=np.float64)
    for _ in range(steps):
        q20 = q11[:, expand]
        tcp, J = tcp_and_jacobian(model.arm, q20)
        q11[:, :N_POSITIONING] += (damped_pinv(J, 0.02) @ (points - tcp)[:, :, None])[:, :, 0]
    q11 = np.clip(q11, model.independent_lower, model.independent_upper)
    return q11[:, expand]


class JoinedPath:
    """Two paths one after the other (the first must end where the second starts, in the
    same configuration: an approach planned to a task's first point, then the task)."""

    def __init__(self, first: FollowedPath, second: FollowedPath) -> None:
        self.first, self.second = first, second
        self._split = float(first.length_ft)
        self.waypoints_s = _readonly(
            np.concatenate([first.waypoints_s, self._split + second.waypoints_s[1:]])
        )
        self.waypoints_ft = _readonly(np.concatenate([first.waypoints_ft, second.waypoints_ft[1:]]))
        self.waypoints_q = _readonly(np.concatenate([first.waypoints_q, second.waypoints_q[1:]]))
        self.max_error_ft = max(first.max_error_ft, second.max_error_ft)
        self.min_tank_clearance_ft = min(first.min_tank_clearance_ft, second.min_tank_clearance_ft)

    @property
    def split_ft(self) -> float:
        """Where the second path begins (ft along the whole)."""
        return self._split

    @property
    def length_ft(self) -> float:
        return self._split + float(self.second.length_ft)

    def _both(self, s: np.ndarray | float, what: str) -> np.ndarray:
        """`first.<what>` or `second.<what>` at each position, each asked only for its own."""
        s = np.asarray(s, dtype=np.float64)
        flat = s.reshape(-1)
        early = flat <= self._split
        a = np.asarray(getattr(self.first, what)(flat[early]))
        b = np.asarray(getattr(self.second, what)(flat[~early] - self._split))
        out = np.empty((flat.size, a.shape[-1]))
        out[early], out[~early] = a, b
        return out.reshape(*s.shape, a.shape[-1])

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        return self._both(s, "point_at")

    def q_at(self, s: np.ndarray | float) -> np.ndarray:
        return self._both(s, "q_at")


# ------------------------------------------------------------------ time scaling


@dataclass(frozen=True, eq=False)
class Timing:
    """A time scaling of a path: progress s (ft) against time t (s) at samples.

    s, t, sdot: `(N,)` position (ft), time (s) and speed (ft/s) at each sample; the
    acceleration is constant between samples. duration_s: total time.
    """

    s: np.ndarray
    t: np.ndarray
    sdot: np.ndarray

    @property
    def duration_s(self) -> float:
        """Time to run the whole path (s)."""
        return float(self.t[-1])

    def s_at(self, t: np.ndarray | float) -> np.ndarray:
        """Progress `(...)` (ft) at times `t` `(...)` (s), clipped to [0, duration]."""
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration_s)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        dt = self.t[k + 1] - self.t[k]
        accel = np.where(dt > 0, (self.sdot[k + 1] - self.sdot[k]) / np.where(dt > 0, dt, 1), 0)
        tau = t - self.t[k]
        return np.minimum(self.s[k] + self.sdot[k] * tau + 0.5 * accel * tau**2, self.s[k + 1])

    def speed_at(self, t: np.ndarray | float) -> np.ndarray:
        """Progress speed `(...)` (ft/s) at times `t` `(...)` (s)."""
        return np.interp(np.asarray(t, dtype=np.float64), self.t, self.sdot)


def time_scale(
    path: Path,
    model: Model,
    *,
    tcp_speed_ft_s: float = DEFAULT_TCP_SPEED_FT_S,
    speed_scale: float = 1.0,
    spacing_ft: float = 0.015,
    margin: float = 0.98,
) -> Timing:
    """The fastest progress along `path` within the joint and TCP limits.

    Samples the path every `spacing_ft` (default: one 50 Hz tick at 0.75 ft/s); between
    samples the progress accelerates uniformly. Every independent joint keeps within
    `margin` of its velocity and acceleration limits, measured as a controller sees them:
    velocities over each interval between samples, accelerations between consecutive
    intervals (`joint_rates`); the TCP keeps within tcp_speed_ft_s x speed_scale. Starts and
    ends at rest.
    """
    if not (tcp_speed_ft_s > 0 and 0 < speed_scale <= 1 and spacing_ft > 0 and 0 < margin <= 1):
        raise ConfigurationError(
            "tcp_speed_ft_s and spacing_ft must be > 0, speed_scale and margin in (0, 1]"
        )
    length = path.length_ft
    n = max(3, math.ceil(length / spacing_ft) + 1)
    s = np.linspace(0.0, length, n)
    if length <= 0:
        zeros = np.zeros(n)
        return Timing(_readonly(s), _readonly(zeros), _readonly(zeros))
    h = s[1] - s[0]
    q = path.q_at(s)[:, _POSITIONING]
    dq = np.gradient(q, h, axis=0)  # (n, 10) rad/ft
    ddq = np.zeros_like(q)
    ddq[1:-1] = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / h**2
    v_max = margin * model.independent_velocity_limits[:N_POSITIONING]
    a_max = margin * model.independent_acceleration_limits[:N_POSITIONING]
    # s is arc length to about 1e-5: keep the TCP a hair under its limit.
    v_tcp = 0.999 * tcp_speed_ft_s * speed_scale
    with np.errstate(divide="ignore"):
        x_velocity = np.min((v_max / np.abs(dq)) ** 2, axis=1)
        x_curvature = np.min(a_max / np.abs(ddq), axis=1)
    x_max = np.minimum(np.minimum(x_velocity, x_curvature), v_tcp**2)
    for _ in range(20):
        x = _profile(dq, ddq, a_max, x_max, float(h))
        t = _times(x, h)
        velocity, acceleration = joint_rates(q, t)
        over_v = np.any(np.abs(velocity) > v_max / margin * (1 + 1e-9), axis=1)  # (n - 1,)
        over_a = np.any(np.abs(acceleration) > a_max / margin * (1 + 1e-9), axis=1)  # (n - 2,)
        if not (over_v.any() or over_a.any()):
            break
        # Slow down where the discrete rates exceed a limit and try again.
        bad = np.zeros(n, dtype=bool)
        bad[:-1] |= over_v
        bad[1:] |= over_v
        bad[:-2] |= over_a
        bad[1:-1] |= over_a
        bad[2:] |= over_a
        x_max = np.where(bad, 0.8 * np.minimum(x_max, x), x_max)
    return Timing(_readonly(s), _readonly(t), _readonly(np.sqrt(x)))


@jit
def _profile(dq, ddq, a_max, x_max, h):
    """sdot^2 `(n,)` at the samples: a backward pass (from where it can still stop at the
    end), then a forward pass (accelerate as hard as allowed, never above the first).

    dq, ddq `(n, J)` rad/ft, rad/ft²; a_max `(J,)` rad/s²; x_max `(n,)` ft²/s²; h ft.
    The acceleration bound of joint j at sdot^2 = x is linear in x,
    |dq_j sddot + ddq_j x| <= a_j, so every step has a closed form.
    """
    n, joints = dq.shape
    x_back = np.empty(n)
    x_back[n - 1] = 0.0
    for k in range(n - 2, -1, -1):
        # The largest x with x + 2 h sddot_min(x) <= x_back[k + 1], where
        # sddot_min(x) = max_j (-a_j / |dq_j| - ddq_j / dq_j x).
        best = x_max[k]
        for j in range(joints):
            if dq[k, j] == 0.0:
                continue
            alpha = -a_max[j] / abs(dq[k, j])
            beta = -ddq[k, j] / dq[k, j]
            coefficient = 1.0 + 2.0 * h * beta
            if coefficient > 0.0:
                best = min(best, (x_back[k + 1] - 2.0 * h * alpha) / coefficient)
        x_back[k] = max(best, 0.0)
    x = np.empty(n)
    x[0] = 0.0
    for k in range(n - 1):
        accel = np.inf
        for j in range(joints):
            if dq[k, j] == 0.0:
                continue
            accel = min(accel, a_max[j] / abs(dq[k, j]) - ddq[k, j] / dq[k, j] * x[k])
        x[k + 1] = min(x[k] + 2.0 * h * max(accel, 0.0), x_back[k + 1])
    return x


def _times(x: np.ndarray, h: float) -> np.ndarray:
    """Times (s) of the samples for sdot^2 = x `(n,)`, uniform acceleration between."""
    sdot = np.sqrt(x)
    average = 0.5 * (sdot[1:] + sdot[:-1])
    dt = h / np.where(average > 0, average, np.inf)
    return np.concatenate([[0.0], np.cumsum(dt)])


def joint_rates(q: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Discrete joint velocities `(n - 1, J)` over each interval and accelerations
    `(n - 2, J)` between consecutive intervals, of samples q `(n, J)` at times t `(n,)`."""
    dt = np.diff(t)
    velocity = np.diff(q, axis=0) / dt[:, None]
    middle = 0.5 * (dt[1:] + dt[:-1])
    acceleration = np.diff(velocity, axis=0) / middle[:, None]
    return velocity, acceleration
