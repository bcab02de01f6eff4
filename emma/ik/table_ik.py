"""Inverse kinematics from a trained table: cell interpolation, then refinement (SPEC 7).

A world target p (ft) maps to the table's grid coordinates: for a plane table
(r, z) = (hypot(x, y), z) with the mast at phi = atan2(y, x); for a volume table the world
point itself. The raw configuration interpolates the 10 positioning joints of the reached
corners of the target's cell (bilinear / trilinear weights, renormalised over the reached
corners of a partial cell). The reached region is the union, over cells, of the convex
hull of their reached corners; a target outside it is answered from the region's edge
(below), or is "out of workspace" and answered for the nearest reachable point instead,
with `ok` False.

Seam cells. Where the table's neighbours lie on different branches of solutions (corners
more than `seam_deg`, 30 deg, apart in some joint; by the floor near the mast the default
table has such cells that no table can avoid, see bench/branches.py), the interpolation of
the corners is far from every target. There a target takes the branch of its cell's
corner of largest weight and interpolates only the corners of that branch (those within
`seam_deg` of it), like a partial cell: `seam` and `partial` say so, and `cell_note` reads
"seam cell: one branch". The map stays continuous within each branch's part of the cell and
across cell edges; it jumps only where the branch switches inside a seam cell, so paths
should not cross seam cells (`emma.motion.paths` goes round them when it can).

Refinement (on by default) takes a fixed number of damped Gauss-Newton steps that project
the raw configuration onto the target: each step finds the configuration nearest the raw
one (joint metric weighted by the velocity limits, so slow joints move least) whose
linearised TCP is the target; a joint that would pass a limit is held at it, a chain point
that would come nearer the tank (floor, wall, dome) than the table's nodes keep (the legal
clearance and the trainer's margin, `emma.training.es.CLEARANCE_MARGIN_FT`) is held at that
distance, and the step solved again. The result is a continuous, single-valued function of
the target: a closed TCP path gives a closed joint path. Where the fixed steps leave the TCP
more than `retry_ft` (1e-7 ft) from the target (a start far from it: a seam cell's branch),
up to `extra_iterations` more steps follow until it is within 1e-10 ft; the answer then
differs from the fixed steps' by less than their error, so the map stays continuous to
that order. For a plane table the mast stays at phi and the other 9 positioning joints are
refined, but in a cell with corners of the edge layer (below): there the mast is free too,
its weight scaled by those corners' share of the interpolation (`_ik_kernels._layer_share`:
0 on a face the cell shares with a cell of reached corners, so the map stays continuous
there, and 1 at a layer node; it turns on past -180 or 180 deg, one pose). Every answer
is checked: TCP error, joint limits, tank and self clearance (SPEC section 3).

The edge layer (issue 18). The reached cells are not the arm's reach: beside unreached
nodes some targets outside the hull of a cell's reached corners are reached by a legal arm.
So `TableIK` gives the unreached nodes round the reached ones configurations of their own
(`_edge_layer`, computed once per table in a process, `edge_layer`): in up to `EDGE_LAYERS`
rounds, each unreached node with a filled face neighbour takes the legal configuration
nearest it that the continuation (below) finds from that neighbour's, keeping within
`seam_deg` of the filled nodes round it (no new seam cell; only where those lie on different
branches already is the nearest legal one taken, a seam cell). A plane table's layer may
turn the mast off the plane (the yaws then reach out of it), to either side; each piece of
face-connected layer nodes is then put on one side (`_one_side`: mirror twins), so that no
cell interpolates the mast back through the plane between two sides. The interpolated mast of a
plane table is 0 at its nodes and that offset at the layer's, added to the target's
azimuth. The cells then interpolate the layer's corners like reached ones, so a target
beyond the hull of the reached corners is interpolated and refined like any other: a
single-valued function of the target (a closed TCP path gives a closed joint path),
continuous where the refinement converges. An exact (within `retry_ft`), legal answer there is `ok`
and `extrapolated`, with `hull_distance_ft` its distance from the hull of the reached
corners; `contains` and `nearest` keep to that hull.

Where the layer's answer is not exact or not legal (or the target lies beyond the layer), a
refined query is answered by continuation (`_ik_kernels.extend_kernel`): from the layer's
legal answer, else the answer at the hull's nearest point, the target moves out in equal
steps, each refined with every positioning joint free and checked for legality; where that
does not reach, a search moves the TCP towards the target while it gets nearer legally,
and either reaches it (`extrapolated`) or names the nearest point a legal configuration
reaches (`nearest_ft` of an "out of workspace" answer). `extrapolate=False` keeps the hull
alone: no layer, and the hull's nearest point.

The work runs in one numba kernel per batch (`emma.ik._ik_kernels`; split over threads for
large batches) with a numpy version of each step when numba is off; a single float64
target takes a short path through Python (about 20 us raw).
"""

from __future__ import annotations

import hashlib
import math
from typing import Any

import numpy as np

from emma.arm import _kernels
from emma.arm._kernels import OP_KIND, ROT_Z, TRANS_Z
from emma.arm.clearance import self_pairs, tank_clearances
from emma.arm.kinematics import chain_ops
from emma.arm.model import Model
from emma.arm.spec import N_JOINTS, N_LINKS, N_POINTS, N_POSITIONING
from emma.errors import ConfigurationError, EmmaError, ModelMismatchError, ShapeError
from emma.ik import _ik_kernels
from emma.ik._ik_kernels import CHUNK, R_ILLEGAL, R_OK, R_OUT, STATUS_EXTRAPOLATED, STATUS_OUTSIDE
from emma.ik._numpy import _INDEPENDENT_OF_JOINT, _turned
from emma.ik.answers import (
    _NO_MAST,
    _NO_OFFSET,
    ABOVE_TOLERANCE,
    CELL_NOTES,
    DEFAULT_TOLERANCE_FT,
    EDGE_MARGIN_FT,
    EXTRAPOLATED,
    NOT_LEGAL,
    OUT_OF_WORKSPACE,
    PARTIAL_CELL,
    REASONS,
    REFINEMENT_NOT_LEGAL,
    SEAM_CELL,
    SEAM_DEG,
    SLIDE_DAMPING,
    IKResult,
    _Raw,
)
from emma.ik.beyond import Beyond
from emma.ik.cells import _build_cells, _cell_args, expand_q10
from emma.ik.layer_cache import _cached_layer, _keep_layer, _table_digest
from emma.ik.nearest import _kernel_input
from emma.ik.numpy_path import NumpyPath
from emma.tables.table import Table
from emma.training.es import CLEARANCE_MARGIN_FT
from emma.training.reachability import nearest_legal
from emma.validate import as_array, as_points

_EDGE_LAYERS: dict[tuple[Any, ...], tuple[np.ndarray, np.ndarray]] = {}
"""Edge layers computed in this process, by model, table contents and settings (a table
is immutable; every TableIK of the same ones shares its layer)."""
_PARALLEL_FROM = 4 * CHUNK  # batches at least this large are spread over threads


def _bend_bounds(model: Model) -> np.ndarray:
    """Per chain point k, a bound (rad) on the angle between links k - 1 and k, from the
    joint limits: the sum of the largest x and y rotations there (z turns no link axis)."""
    ops = chain_ops(model.arm).table
    bounds = np.full(N_POINTS, np.inf)
    point, bend = 0, 0.0
    for kind, joint, cos, sin, _ in ops:
        if int(kind) == TRANS_Z:
            point += 1
            if point >= 2:
                bounds[point - 1] = bend
            bend = 0.0
        elif int(kind) != ROT_Z:
            j = int(joint)
            if j >= 0:
                bend += max(abs(float(model.lower[j])), abs(float(model.upper[j])))
            else:
                bend += abs(math.atan2(sin, cos))
    return bounds


def _pair_reach2(model: Model) -> np.ndarray:
    """Per checked link pair, the squared centre distance beyond which the two capsules
    are clear whatever their directions (ft²), -1 for pairs that the joint limits keep
    clear, then the self clearance (ft): `(P + 1,)`.

    Links i and i + 2 are clear when both bends between them stay under 90 deg: along the
    middle link, link i lies behind its start and link i + 2 beyond its end, so they are at
    least the middle link's length apart. (The check tests the limits first.)
    """
    pairs = self_pairs()
    arm = model.arm
    lengths, radii = np.array(arm.link_lengths_ft), np.array(arm.link_radii_ft)
    reach = (0.5 * lengths + radii)[pairs].sum(axis=1) + arm.self_clearance_ft
    reach2 = reach**2
    bend = _bend_bounds(model)
    i, j = pairs[:, 0], pairs[:, 1]
    straight = (j == i + 2) & (bend[np.minimum(i + 1, N_POINTS - 1)] < math.pi / 2)
    straight &= bend[np.minimum(i + 2, N_POINTS - 1)] < math.pi / 2
    gap = lengths[np.minimum(i + 1, N_LINKS - 1)] - radii[i] - radii[j]
    reach2[straight & (gap >= arm.self_clearance_ft)] = -1.0
    return np.append(reach2, arm.self_clearance_ft)


def _checked_pairs(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """The link pairs the kernel checks `(P, 2)` and their `_pair_reach2` `(P + 1,)`:
    those that the joint limits keep clear are left out."""
    reach2 = _pair_reach2(model)
    kept = reach2[:-1] >= 0
    pairs = np.ascontiguousarray(self_pairs()[kept])
    return np.append(reach2[:-1][kept], reach2[-1]), pairs


def _point_required(model: Model, margin_ft: float = CLEARANCE_MARGIN_FT) -> np.ndarray:
    """Per chain point, the tank distance refinement keeps it at `(13,)` (ft): the legal
    clearance plus a margin (the trainer's) plus the largest radius of the links that end
    there; -inf (not held) for point 0, in the riser, and for the TCP, which the target
    places."""
    arm = model.arm
    radii = np.array(arm.link_radii_ft)
    required = np.full(N_POINTS, -np.inf)
    for point in range(1, N_POINTS - 1):
        links = [link for link in (point - 1, point) if 1 <= link < N_LINKS]
        required[point] = arm.tank_clearance_ft + margin_ft + radii[links].max()
    return required


def _point_ops(ops: np.ndarray) -> np.ndarray:
    """Per chain point, the index of the operation that ends its link `(13,)` (0 for the
    actuation package): the operations before it move the point."""
    ends = np.flatnonzero(ops[:, OP_KIND] == TRANS_Z)
    return np.concatenate([[0], ends]).astype(np.int64)


NEAREST_BACK_FT = 0.003
"""A nearest point is moved this far back from its target, so that the IK answers it."""
NEAREST_GAIN_FT = 1e-3
"""A nearer point found by `TableIK.nearest_answered` counts only when this much nearer."""
SHARED_KEEP = 4
"""How many shared IKs a process keeps (the active one and a few it just replaced)."""
_SHARED: dict[str, TableIK] = {}


class UnsharedIKError(EmmaError):
    """A pickled plan names a table IK this process does not hold (the table changed)."""


def _shared_ik(key: str) -> TableIK:
    ik = _SHARED.get(key)
    if ik is None:
        raise UnsharedIKError(
            f"a plan names the table IK {key[:12]}..., which this process does not hold: "
            "the table or the world changed while it was planned"
        )
    return ik


class TableIK(Beyond, NumpyPath):
    """IK from a trained table for one model (immutable once built).

    tolerance_ft: TCP error allowed for `ok` (default: the table's tolerance, else 1 inch).
    iterations, damping: refinement steps and their relative damping.
    extra_iterations, retry_ft: steps added (at most) where the fixed ones leave the TCP
    more than retry_ft (ft) from the target; they stop within 1e-10 ft.
    seam_deg: cell corners further apart than this in one joint are on different branches
    (the cell is a seam cell; inf: never).
    extrapolate: answer refined queries beyond the reached cells, from the edge layer or
    by continuation (`IKResult.extrapolated`), and find the nearest point an unreachable
    target's continuation reaches (default); False: the reached cells' hull alone.
    use_kernels: force the numba kernels on or off (default: on when numba runs).
    edge_layer: build the edge layer (with `extrapolate`; default: when numba runs, which
    builds it whatever use_kernels says; without numba the loops take about a minute for
    the default table, so it is left out unless asked for, and targets beyond the reached
    cells go to the continuation).
    """

    def __init__(
        self,
        model: Model,
        table: Table,
        *,
        tolerance_ft: float | None = None,
        iterations: int = 5,
        damping: float = 1e-9,
        extra_iterations: int = 25,
        retry_ft: float = 1e-7,
        seam_deg: float = SEAM_DEG,
        extrapolate: bool = True,
        use_kernels: bool | None = None,
        edge_layer: bool | None = None,
    ) -> None:
        if table.model_hash and table.model_hash != model.hash:
            raise ModelMismatchError(
                "the table was trained for another robot/tank model than the one given; "
                "retrain it or pass the model it was trained for"
            )
        if tolerance_ft is None:
            tolerance_ft = float(table.meta.get("tolerance_ft", DEFAULT_TOLERANCE_FT))
        if not (math.isfinite(tolerance_ft) and tolerance_ft > 0):
            raise ConfigurationError(f"tolerance_ft must be positive; got {tolerance_ft}")
        if iterations < 0 or extra_iterations < 0:
            raise ConfigurationError(
                f"iterations and extra_iterations must be >= 0; got {iterations}, "
                f"{extra_iterations}"
            )
        if not retry_ft > 0:
            raise ConfigurationError(f"retry_ft must be positive; got {retry_ft}")
        if not seam_deg > 0:
            raise ConfigurationError(f"seam_deg must be positive (inf: no seams); got {seam_deg}")
        if not table.reached.any():
            raise ConfigurationError("the table has no reached node: nothing is reachable")
        options = (tolerance_ft, iterations, damping, extra_iterations, retry_ft, seam_deg)
        self._share_key = hashlib.sha256(
            repr(
                (table.meta.get("checksum_sha256"), model.hash, options, extrapolate,
                 use_kernels, edge_layer)
            ).encode()
        ).hexdigest()  # fmt: skip
        use = _kernels.AVAILABLE if use_kernels is None else bool(use_kernels)
        if use and not _kernels.AVAILABLE:
            raise ConfigurationError("use_kernels=True but numba is off (EMMA_NUMBA=0)")
        self._model = model
        self._table = table
        self._tolerance_ft = float(tolerance_ft)
        self._plane = table.grid.kind == "plane"
        self._seam_deg = float(seam_deg)
        self._hull_cells = _build_cells(table, math.radians(seam_deg))
        self._kernels = use
        # The compiled check knows the tank, not its contents: with contents, every answer
        # it passes is checked again by emma.arm.clearance's world kernels (`_contents_check`).
        self._numpy_check = not use
        self._contents = not model.tank.is_empty
        free = np.ones(N_POSITIONING, dtype=bool)
        free[0] = not self._plane  # a plane table's mast is the target's azimuth
        ops = chain_ops(model.arm)
        self._refine_args = (
            free,
            np.ascontiguousarray(model.independent_velocity_limits[:N_POSITIONING] ** 2),
            np.ascontiguousarray(model.independent_lower[:N_POSITIONING]),
            np.ascontiguousarray(model.independent_upper[:N_POSITIONING]),
            _INDEPENDENT_OF_JOINT,
            int(iterations),
            float(damping),
            _point_required(model),
            np.array(
                [model.tank.radius_ft, model.tank.dome_center_z_ft, model.tank.dome_radius_ft]
            ),
            int(extra_iterations),
            float(retry_ft),
            _point_ops(ops.table),
        )
        self._extrapolate = bool(extrapolate)
        # Beyond the reached cells: every positioning joint free (a plane table's mast may
        # leave the target's azimuth: the yaws then reach out of the plane), the chain
        # points held at the legal clearance.
        self._edge_refine_args = (
            np.ones(N_POSITIONING, dtype=bool),
            *self._refine_args[1:7],
            _point_required(model, EDGE_MARGIN_FT),
            *self._refine_args[8:],
        )
        self._slide_refine_args = tuple(
            (*self._edge_refine_args[:6], damping, *self._edge_refine_args[7:])
            for damping in SLIDE_DAMPING
        )
        arm, tank = model.arm, model.tank
        self._check_args = (
            ops.table,
            float(ops.z_top),
            np.ascontiguousarray(model.lower),
            np.ascontiguousarray(model.upper),
            np.array(arm.link_radii_ft),
            np.array([tank.radius_ft, tank.dome_center_z_ft, tank.dome_radius_ft]),
            float(arm.tank_clearance_ft),
            *_checked_pairs(model),
        )
        self._hull_cell_args = _cell_args(self._hull_cells)
        self._cells, self._cell_args = self._hull_cells, self._hull_cell_args
        self._layer = np.zeros(table.grid.size, dtype=bool)
        if edge_layer is None:
            edge_layer = _kernels.AVAILABLE
        if self._extrapolate and edge_layer:
            key = (
                model.hash,
                _table_digest(table),
                self._seam_deg,
                iterations,
                damping,
                extra_iterations,
                retry_ft,
            )
            layer = _EDGE_LAYERS.get(key) or _cached_layer(key)
            if layer is None:
                layer = self._edge_layer()
                _keep_layer(key, layer)
                if len(_EDGE_LAYERS) >= 16:
                    _EDGE_LAYERS.clear()
            _EDGE_LAYERS[key] = layer
            q10, filled = layer
            if filled.any():
                self._layer = filled
                self._cells = _build_cells(table, math.radians(seam_deg), (q10, filled))
                self._cell_args = _cell_args(self._cells)

    # ---------------------------------------------------------------- properties

    # ------------------------------------------------------------------ sharing

    @property
    def share_key(self) -> str:
        """What names this IK across processes: its table's checksum, the model's hash and
        the options. Two processes that build the IK of the same file for the same model
        get the same key."""
        return self._share_key

    def share(self) -> TableIK:
        """Let plans pickled in another process name this IK instead of carrying it: a
        pickled `TableIK` is its key, and unpickles to the IK this process shared under it
        (`UnsharedIKError` if none). Returns self."""
        _SHARED[self._share_key] = self
        while len(_SHARED) > SHARED_KEEP:
            _SHARED.pop(next(iter(_SHARED)))
        return self

    def __reduce__(self) -> tuple[object, ...]:
        return (_shared_ik, (self._share_key,))

    @property
    def model(self) -> Model:
        """The model the table serves."""
        return self._model

    @property
    def table(self) -> Table:
        """The table interpolated."""
        return self._table

    @property
    def tolerance_ft(self) -> float:
        """The TCP error allowed for `ok` (ft)."""
        return self._tolerance_ft

    @property
    def is_plane(self) -> bool:
        """True for a plane table (the mast carries it round the tank)."""
        return self._plane

    @property
    def uses_kernels(self) -> bool:
        """True when the numba kernels run."""
        return self._kernels

    def nearest_answered(self, target_ft: np.ndarray, nearest_ft: np.ndarray) -> np.ndarray:
        """For one unreachable target `(3,)` ft, the nearest point `(3,)` that a legal arm
        reaches and this IK answers, searched beyond the continuation's own nearest point
        `nearest_ft` (a local answer: near the mast, where the table has no cells, it can
        be feet from the true nearest).

        A short multi-start search (`emma.training.reachability.nearest_legal`, 4 starts and the
        continuation's answer, about 0.1 s) finds a nearer legal point; of it, and of the
        points on the way to it, the first the IK answers (moved `NEAREST_BACK_FT` back
        from the target, as the continuation's own is) is returned, else `nearest_ft`.
        For a single target that is refused (a command), not for bulk queries.
        """
        target = np.asarray(target_ft, dtype=np.float64).reshape(3)
        start = np.asarray(nearest_ft, dtype=np.float64).reshape(3)
        own = float(np.linalg.norm(start - target))
        q10 = self._model.reduce(np.asarray(self.solve(start[None]).q))[:, :N_POSITIONING]
        found = nearest_legal(
            self._model, target[None], starts=4, stop_when_exact=False, extra_starts=q10[:, None]
        )
        candidate = np.asarray(found.tcp_ft[0], dtype=np.float64)
        if not (np.all(np.isfinite(candidate)) and found.distance_ft[0] < own - NEAREST_GAIN_FT):
            return start
        for share in (1.0, 0.75, 0.5, 0.25):
            point = start + share * (candidate - start)
            away = target - point
            point = point - NEAREST_BACK_FT * away / max(float(np.linalg.norm(away)), 1e-12)
            if float(np.linalg.norm(point - target)) >= own:
                break
            if bool(self.solve(point[None]).ok[0]):
                return point
        return start

    def interpolate(self, points: np.ndarray) -> np.ndarray:
        """The bare table interpolation `(..., 20)` rad for world points `(..., 3)` (ft):
        no refinement, no checks, NaN where a point is outside the cells (the reached
        corners' and the edge layer's). For previews and bulk use; `solve` is the checked
        answer."""
        p = as_points(points)
        flat = _kernel_input(p.reshape(-1, 3))
        q10, status = self._interpolate(self._coords(flat))
        if self._plane:
            q10[:, 0] = _turned(q10[:, 0], np.arctan2(flat[:, 1], flat[:, 0]))
        q = expand_q10(q10)
        q[status == STATUS_OUTSIDE] = np.nan
        return q.reshape(*p.shape[:-1], N_JOINTS)

    # ---------------------------------------------------------------- solving

    def solve(
        self,
        points: np.ndarray,
        refine: bool = True,
        *,
        mast: np.ndarray | None = None,
        offset_q10: np.ndarray | None = None,
    ) -> IKResult:
        """IK for world targets `points` `(..., 3)` (ft).

        refine: take the refinement steps (default) or return the raw interpolation.
        mast: `(...)` rad, the mast angle to use instead of atan2(y, x) (plane tables;
        paths pass a continuous angle); offset_q10: `(..., 10)` rad added to the raw
        configuration before refining (paths blend from a start configuration with it).
        Raises `ShapeError` or `NonFiniteError` for bad input; an unreachable target is a
        result (`ok` False, reason "out of workspace"), not an error.
        """
        single = self._solve_single(points, refine, mast, offset_q10)
        if single is not None:
            return single
        p = as_points(points)
        batch = p.shape[:-1]
        flat = _kernel_input(p.reshape(-1, 3))
        n = flat.shape[0]
        mast_flat = _NO_MAST
        if mast is not None:
            values = as_array(np.asarray(mast, dtype=np.float64)[..., None], (1,), "mast")
            if values.shape[:-1] != batch:
                raise ShapeError(f"mast must have shape {batch}; got {values.shape[:-1]}")
            mast_flat = _kernel_input(values.reshape(n))
        offset = _NO_OFFSET
        if offset_q10 is not None:
            values = as_array(offset_q10, (N_POSITIONING,), "offset_q10")
            if values.shape[:-1] != batch:
                raise ShapeError(f"offset_q10 must have shape {(*batch, 10)}; got {values.shape}")
            offset = _kernel_input(values.reshape(n, N_POSITIONING))
        raw, n_outside = self._run(flat, mast_flat, offset, refine)
        nearest, hull_distance = flat, np.zeros(n)
        if n_outside or (raw.status == STATUS_EXTRAPOLATED).any():
            nearest, hull_distance = self._answer_outside(flat, raw, mast_flat, offset, refine)
        return IKResult(
            q=raw.q.reshape(*batch, N_JOINTS),
            error_ft=raw.error.reshape(batch),
            nearest_ft=nearest.reshape(*batch, 3),
            raw_q=raw.raw.reshape(*batch, N_JOINTS),
            refined=bool(refine),
            code=raw.reason.reshape(batch),
            status=raw.status.reshape(batch),
            hull_distance_ft=hull_distance.reshape(batch),
        )

    def _solve_single(
        self,
        points: object,
        refine: bool,
        mast: np.ndarray | None = None,
        offset_q10: np.ndarray | None = None,
    ) -> IKResult | None:
        """The scalar fast path of `solve` (one float64 target, with or without a mast
        angle `()` and an offset `(10,)`, finite float64 arrays; the numba kernels on).

        Returns None when it does not apply; `solve` then takes the general path.
        """
        if not (
            self._kernels
            and not self._numpy_check
            and type(points) is np.ndarray
            and points.shape == (3,)
            and points.dtype == np.float64
            and points.flags.writeable
        ):
            return None
        mast_in, offset_in = _NO_MAST, _NO_OFFSET
        if mast is not None:
            if not _plain_float64(mast, ()) or not math.isfinite(float(mast)):
                return None
            mast_in = np.array([float(mast)])
        if offset_q10 is not None:
            if not _plain_float64(offset_q10, (N_POSITIONING,)):
                return None
            if not np.all(np.isfinite(offset_q10)):
                return None
            offset_in = np.array(offset_q10, dtype=np.float64).reshape(1, N_POSITIONING)
        x, y, z = points.tolist()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            as_points(points)  # raises NonFiniteError with the usual message
        target = points.reshape(1, 3)
        out = _Raw.allocate(1, refine)
        outside = _ik_kernels.solve_kernel(
            target,
            mast_in,
            offset_in,
            self._plane,
            bool(refine),
            self._tolerance_ft,
            self._cell_args,
            self._refine_args,
            self._check_args,
            *out,
        )
        if self._contents:
            self._contents_check(out)
        nearest, hull_distance = points, np.zeros(())
        if out.status[0] == STATUS_EXTRAPOLATED:
            outside += self._settle_beyond(out, refine)
        if outside or out.status[0] == STATUS_EXTRAPOLATED:
            nearest, hull_distance = self._answer_outside(target, out, mast_in, offset_in, refine)
            nearest, hull_distance = nearest.reshape(3), hull_distance.reshape(())
        return IKResult(
            q=out.q.reshape(N_JOINTS),
            error_ft=out.error.reshape(()),
            nearest_ft=nearest.copy(),
            raw_q=out.raw.reshape(N_JOINTS),
            refined=bool(refine),
            code=out.reason.reshape(()),
            status=out.status.reshape(()),
            hull_distance_ft=hull_distance,
        )

    def _run(
        self, p: np.ndarray, mast: np.ndarray, offset: np.ndarray, refine: bool
    ) -> tuple[_Raw, int]:
        """Interpolate, refine and check a flat batch `(N, 3)`; also the number outside."""
        if not self._kernels or self._numpy_check:
            out = self._run_numpy(p, mast, offset, refine)
            return out, int((out.status == STATUS_OUTSIDE).sum()) + self._settle_beyond(out, refine)
        n = len(p)
        out = _Raw.allocate(n, refine)
        kernel = _ik_kernels.solve_kernel
        if n >= _PARALLEL_FROM:
            kernel = _ik_kernels.solve_kernel_parallel
        outside = kernel(
            p,
            mast,
            offset,
            self._plane,
            bool(refine),
            self._tolerance_ft,
            self._cell_args,
            self._refine_args,
            self._check_args,
            *out,
        )
        if self._contents:
            self._contents_check(out)
        return out, int(outside) + self._settle_beyond(out, refine)

    def _settle_beyond(self, out: _Raw, refine: bool) -> int:
        """The edge layer's answers beyond the reached hull that are not exact (within
        retry_ft) and legal, or not refined, become outside ones, for `_answer_outside` (in
        place; a legal one keeps its configuration and reason, for the continuation to
        start from); returns how many."""
        failed = out.status == STATUS_EXTRAPOLATED
        if refine:
            failed &= (out.reason != R_OK) | (out.error > self._refine_args[10])
        if not failed.any():
            return 0
        out.status[failed] = STATUS_OUTSIDE
        if not refine:
            out.reason[failed] = R_OUT
        return int(failed.sum())

    def _contents_check(self, out: _Raw) -> None:
        """Mark answers that come too near the tank's contents as not legal (in place)."""
        check = np.flatnonzero(out.reason != R_OUT)
        if check.size == 0:
            return
        model = self._model
        legal = model.arm.tank_clearance_ft
        # Only below the legal clearance does it matter: measure no farther than that.
        clearance = tank_clearances(model, model.chain_points(out.q[check]), cap_ft=legal + 0.5)
        bad = check[clearance < legal]
        out.reason[bad] = R_ILLEGAL


def _plain_float64(array: object, shape: tuple[int, ...]) -> bool:
    """A float64 numpy array of `shape` (what the fast path passes to its kernel as is)."""
    return type(array) is np.ndarray and array.dtype == np.float64 and array.shape == shape


__all__ = [  # the answers' reasons and defaults live in emma.ik.answers
    "ABOVE_TOLERANCE",
    "CELL_NOTES",
    "DEFAULT_TOLERANCE_FT",
    "EXTRAPOLATED",
    "NOT_LEGAL",
    "OUT_OF_WORKSPACE",
    "PARTIAL_CELL",
    "REASONS",
    "REFINEMENT_NOT_LEGAL",
    "SEAM_CELL",
    "IKResult",
    "TableIK",
    "UnsharedIKError",
]
