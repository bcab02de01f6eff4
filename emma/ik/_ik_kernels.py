"""Compiled loops of the table IK (numba): cell interpolation, refinement, result checks.

`solve_kernel` runs the three steps for a flat batch of targets in one call and writes into
arrays the caller allocated, like the chain kernels of `emma.arm._kernels` (whose rotation and
segment distance it reuses; its chain walks take one cosine and sine per positioning joint,
since the coupled joints share their angles); `solve_kernel_parallel` splits a large batch
over threads.
`emma.ik.table_ik` holds the numpy versions of the same steps, used when EMMA_NUMBA=0; tests check
both agree.

Cells. A grid of `d` axes (2 or 3) has cells between neighbouring nodes; corner `k` of a
cell sits at offset `(k >> a) & 1` along axis `a`. A cell's *pattern* has bit `k` set when
corner `k` is reached. The reached part of a cell is the convex hull of its reached
corners; a point `u` (local coordinates in [0, 1]^d) lies in it when `a . u <= h[pattern, a]`
for every direction `a` of {-1, 0, 1}^d (the facet normals of every hull of cube corners in
up to 3-D are among them; `h` is the support function of the reached corners).

Seams. A cell whose reached corners differ by more than the seam bound in some joint
(corners on different branches of solutions: no configuration between them reaches the
targets in between) is a *seam cell*. There the point takes the branch of its *anchor*, the
corner of largest interpolation weight, and interpolates only the corners within the bound
of the anchor (`branch[cell, anchor]`, a pattern of corners), with the weights renormalised
over them. Within a branch's part of the cell the map stays continuous; on a face it shares
with another cell both choose from the face's own corners alike (the anchor and its mask
depend only on them there), so the only discontinuity is the switch of anchor inside a seam
cell. Refinement then starts far from the target more often: it takes more steps there.

Argument bundles (tuples, built once by `emma.ik.table_ik.TableIK`):
cells = (axes (d, L) ft padded, axis_len (d,), strides (d, 2) cell and node strides,
corner_offsets (2^d,), pattern (cells,), hull_h (patterns, D), directions (D, d),
node_q10 (nodes, 10) rad, seam (cells,) bool, branch (cells, 2^d) corner patterns,
reached_pattern (cells,): the pattern of the corners the table reached, without the edge
layer (see `emma.ik.table_ik`'s module docstring));
refine = (free (10,) bool, inverse_weight2 (10,), lower (10,), upper (10,) rad,
independent_of_joint (20,), iterations, damping, point_required (13,) ft: the tank
distance each chain point keeps (-inf: not held), tank (wall radius, dome centre z, dome
radius) ft, extra_iterations, retry_ft);
check = (ops (K, 5), z_top ft, lower (20,), upper (20,) rad, radii (12,) ft, tank (wall
radius, dome centre z, dome radius) ft, tank clearance ft, pair_reach2 (P + 1,): per link
pair the squared centre distance beyond which it is clear (ft²), then the self clearance
(ft), pairs (P, 2)).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from emma.arm._kernels import (
    OP_COS,
    OP_JOINT,
    OP_KIND,
    OP_LENGTH,
    OP_SIN,
    TRANS_Z,
    _rotate,
    _segment_distance,
    jit,
)

try:
    from numba import prange
except ImportError:  # pragma: no cover - numba is a dependency; this is the fallback
    prange = range  # type: ignore[misc]

STATUS_FULL, STATUS_PARTIAL, STATUS_OUTSIDE, STATUS_SEAM, STATUS_EXTRAPOLATED = 0, 1, 2, 3, 4
"""Where a point lies: a cell with all corners reached, a partial cell, neither, or a seam
cell (interpolated over the corners of one branch); `solve_kernel` writes
STATUS_EXTRAPOLATED for a point interpolated with the edge layer beyond the hull of its
cell's reached corners."""

CHECK_OK, CHECK_LIMITS, CHECK_TANK, CHECK_SELF = 0, 1, 2, 3
"""Why a configuration is not legal (0: it is)."""

R_OK, R_OUT, R_ILLEGAL, R_REFINE_ILLEGAL, R_PARTIAL, R_TOLERANCE, R_SEAM = range(7)
"""Reason codes of an IK answer (the strings are `emma.ik.table_ik.REASONS`, in this order)."""

EPS = 1e-9
"""Slack of the cell tests, in cell units: points on a cell's edge belong to it."""


@jit
def _wrap(angle):
    """The angle in [-pi, pi) (rad), like numpy's remainder(angle + pi, 2 pi) - pi."""
    return angle - 2.0 * math.pi * math.floor((angle + math.pi) / (2.0 * math.pi))


@jit
def _interpolate_one(coord, cells, wrap_mast, skip, cell_index, u, weights, out_q10):
    """Raw q10 of one point from grid coordinates `coord` (d,); returns its STATUS_* and
    the pattern of the corners it interpolated.

    skip: a pattern of corners a seam cell's answer may not use (0: none; the branches
    already tried); when it leaves none, the pattern returned is 0. cell_index (d,), u (d,),
    weights (2^d,) are scratch; out_q10 (10,) is 0 when outside.
    """
    axes, axis_len, strides, corner_offsets, pattern_of, hull_h, directions, node_q10 = cells[:8]
    seam_of, branch = cells[8], cells[9]
    d = axes.shape[0]
    n_corners = corner_offsets.shape[0]
    for j in range(10):
        out_q10[j] = 0.0
    for a in range(d):
        x = coord[a]
        lo = 0
        hi = axis_len[a] - 2
        # Largest c in [0, n - 2] with axes[a, c] <= x (binary search).
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if axes[a, mid] <= x:
                lo = mid
            else:
                hi = mid - 1
        t = (x - axes[a, lo]) / (axes[a, lo + 1] - axes[a, lo])
        if not (t >= -EPS and t <= 1.0 + EPS):
            return STATUS_OUTSIDE, 0
        cell_index[a] = lo
        u[a] = min(max(t, 0.0), 1.0)
    cell = 0
    base = 0
    for a in range(d):
        cell += cell_index[a] * strides[a, 0]
        base += cell_index[a] * strides[a, 1]
    pattern = pattern_of[cell]
    if pattern == 0:
        return STATUS_OUTSIDE, 0
    full = pattern == (1 << n_corners) - 1
    for k in range(0 if full else directions.shape[0]):  # a full cell holds its square
        s = 0.0
        for a in range(d):
            s += directions[k, a] * u[a]
        if s > hull_h[pattern, k] + EPS:
            return STATUS_OUTSIDE, 0
    total = 0.0
    first = -1
    for k in range(n_corners):
        weights[k] = 0.0
        if (pattern >> k) & 1:
            w = 1.0
            for a in range(d):
                w *= u[a] if (k >> a) & 1 else 1.0 - u[a]
            weights[k] = w
            total += w
            if first < 0:
                first = k
    seam = seam_of[cell]
    used = pattern
    if seam:
        # One branch: the corners near the (not skipped) corner of largest weight.
        anchor = -1
        for k in range(n_corners):
            usable = (pattern >> k) & 1 and not (skip >> k) & 1
            if usable and (anchor < 0 or weights[k] > weights[anchor]):
                anchor = k
        if anchor < 0:
            return STATUS_SEAM, 0
        used = branch[cell, anchor] & ~skip
        total = 0.0
        first = -1
        for k in range(n_corners):
            if not (used >> k) & 1:
                weights[k] = 0.0
            total += weights[k]
            if first < 0 and (used >> k) & 1:
                first = k
        if not total > 0.0:  # a branch with no weight here gives no answer
            return STATUS_SEAM, 0
    mast_ref = node_q10[base + corner_offsets[first], 0]
    for k in range(n_corners):
        w = weights[k] / total
        if w == 0.0:
            continue
        node = base + corner_offsets[k]
        for j in range(10):
            value = node_q10[node, j]
            if j == 0 and wrap_mast:
                # Unwrap round the first corner so 179 deg and -179 deg average to 180.
                value = mast_ref + _wrap(value - mast_ref)
            out_q10[j] += w * value
    if wrap_mast:
        out_q10[0] = _wrap(out_q10[0])
    if seam:
        return STATUS_SEAM, used
    return (STATUS_FULL if full else STATUS_PARTIAL), used


@jit
def interpolate_kernel(coords, cells, wrap_mast, out_q10, out_status):
    """Raw q10 (N, 10) and STATUS_* (N,) of grid coordinates (N, d) (ft)."""
    d = coords.shape[1]
    cell_index = np.empty(d, dtype=np.int64)
    u = np.empty(d)
    weights = np.empty(cells[3].shape[0])
    for n in range(coords.shape[0]):
        out_status[n] = _interpolate_one(
            coords[n], cells, wrap_mast, 0, cell_index, u, weights, out_q10[n]
        )[0]


@jit
def _expand(q10, independent_of_joint, q20):
    """q20 (1, 20) <- the 20 joint angles of q10 (10,), gripper closed."""
    for j in range(20):
        i = independent_of_joint[j]
        q20[0, j] = q10[i] if i < 10 else 0.0


ACTIVE_SET_TRIES = 6
"""Re-solves per refinement step after joints that would pass a limit are held at it or
chain points that would come too near the tank are held at their distance."""

CLEARANCE_ROWS = 3
"""Chain points a refinement step can hold at their tank distance at once."""

CLEARANCE_BAND_FT = 1.0
"""Chain points nearer than this to their tank distance are watched by a refinement step."""

PIVOT_SHARE = 1e-3
"""A chain point's row whose Cholesky pivot is below this share of its diagonal (the joints
left can hardly serve it beside the rows before) is left out of the step."""

MAX_STEP_RAD = 0.25
"""Largest change of a joint in one refinement step (rad): a longer step is shortened, all
joints alike (a trust region where the start is far from the target)."""

CONVERGED_FT = 1e-10
"""TCP error at which the extra refinement steps stop (ft)."""

M_ROWS = 3 + CLEARANCE_ROWS
"""Rows of a refinement step at most: the TCP's 3, then the chain points held."""


@jit
def _refine_scratch(n_ops):
    """The scratch arrays of `_refine_one` for a chain of n_ops operations (see there)."""
    return (
        np.empty((10, 2)),  # cos_sin
        np.empty((3, 3)),  # R
        np.empty((n_ops, 6)),  # frames
        np.empty((13, 3)),  # points
        np.empty((M_ROWS + 13, 10)),  # C
        np.empty((M_ROWS, M_ROWS)),  # A
        np.empty((4, 13)),  # values
        np.empty(10),  # q_new
        np.empty(CLEARANCE_ROWS, dtype=np.int64),  # rows
        np.empty((2, 13), dtype=np.bool_),  # flags
    )


@jit
def _solve_rows(A, values, flags, m):
    """y = values[2, :m] <- the solution of A[:m, :m] y = values[1, :m] for a symmetric
    positive definite A, by Cholesky in row order (in place: A's lower triangle becomes the
    factor). A row after the first 3 whose pivot is below PIVOT_SHARE of its diagonal is
    left out (flags[1, r] False, y[r] = 0), as is any row with no positive pivot."""
    kept = flags[1]
    for r in range(m):
        kept[r] = True
        diagonal = A[r, r]
        for c in range(r + 1):
            if not kept[c]:
                A[r, c] = 0.0
                continue
            s = A[r, c]
            for k in range(c):
                s -= A[r, k] * A[c, k]
            if c < r:
                A[r, c] = s / A[c, c]
            elif s > 0.0 and (r < 3 or s > PIVOT_SHARE * diagonal):
                A[r, r] = math.sqrt(s)
            else:
                kept[r] = False
                for k in range(r + 1):
                    A[r, k] = 0.0
    for r in range(m):  # L z = rhs
        if not kept[r]:
            values[2, r] = 0.0
            continue
        s = values[1, r]
        for k in range(r):
            s -= A[r, k] * values[2, k]
        values[2, r] = s / A[r, r]
    for r in range(m - 1, -1, -1):  # L^T y = z
        if not kept[r]:
            continue
        s = values[2, r]
        for k in range(r + 1, m):
            s -= A[k, r] * values[2, k]
        values[2, r] = s / A[r, r]


@jit
def _walk(q10, ops, z_top, independent_of_joint, cos_sin, R, frames, points, J):
    """Chain points (13, 3) ft and d TCP / d q10 into J[:3] (3, 10) ft/rad of the 20 angles
    that q10 drives; per joint operation k its world axis and origin in frames[k] (6,),
    for the Jacobians of other chain points.

    The walk of `emma.arm._kernels.jacobian_kernel` (`_chain_points`), summing the columns of
    coupled joints (a coupled input moves all its joints). cos_sin (10, 2) and R (3, 3)
    are scratch.
    """
    _chain_points(q10, ops, z_top, independent_of_joint, cos_sin, R, points, frames)
    px, py, pz = points[12, 0], points[12, 1], points[12, 2]
    for r in range(3):
        for i in range(10):
            J[r, i] = 0.0
    for k in range(ops.shape[0]):
        j = int(ops[k, OP_JOINT])
        if int(ops[k, OP_KIND]) == TRANS_Z or j < 0:
            continue
        i = independent_of_joint[j]
        if i >= 10:
            continue
        dx = px - frames[k, 3]
        dy = py - frames[k, 4]
        dz = pz - frames[k, 5]
        J[0, i] += frames[k, 1] * dz - frames[k, 2] * dy
        J[1, i] += frames[k, 2] * dx - frames[k, 0] * dz
        J[2, i] += frames[k, 0] * dy - frames[k, 1] * dx


@jit
def _tank_normal(x, y, z, radius, dome_center_z, dome_radius):
    """Distance (ft) of the point (x, y, z) to the nearest of floor, wall and dome
    (positive inside) and its gradient (nx, ny, nz): the unit direction away from it."""
    radial = math.sqrt(x * x + y * y)
    dz = z - dome_center_z
    rho = math.sqrt(radial * radial + dz * dz)
    distance, nx, ny, nz = z, 0.0, 0.0, 1.0
    wall = radius - radial
    if wall < distance and radial > 0.0:
        distance, nx, ny, nz = wall, -x / radial, -y / radial, 0.0
    dome = dome_radius - rho
    if dome < distance and rho > 0.0:
        distance, nx, ny, nz = dome, -x / rho, -y / rho, -dz / rho
    return distance, nx, ny, nz


@jit
def _refine_cell(
    share, mast_turns, target, q_ref, q_start, iterations, stop_ft, refine, layer_refine, ops,
    z_top, work, q,
):  # fmt: skip
    """`_refine_one` with the bundle of the cell: in a plane table's cell where the edge
    layer has a share of the interpolation (share > 0), layer_refine (the mast free, its
    weight already scaled by share) and, when the mast turns a whole turn, a start that an
    earlier refinement wrapped taken back near the reference first and the result wrapped
    after (as `ik._refine_numpy`); else refine. (Two calls, not one bundle chosen: the
    bundles are of different types.)"""
    if share > 0.0:
        for i in range(10):
            q[i] = q_start[i]
        if mast_turns:
            q[0] = q_ref[0] + _wrap(q[0] - q_ref[0])
        _refine_one(target, q_ref, q, iterations, stop_ft, layer_refine, ops, z_top, work, q)
        if mast_turns:
            q[0] = _wrap(q[0])
    else:
        _refine_one(target, q_ref, q_start, iterations, stop_ft, refine, ops, z_top, work, q)


@jit
def _refine_one(target, q_ref, q_start, iterations, stop_ft, refine, ops, z_top, work, q):
    """Damped Gauss-Newton projection of the reference q_ref (10,) onto the target (3,),
    from q_start (10,), in `iterations` steps (fewer when the TCP error reaches stop_ft;
    0 for none: all steps). Writes q (10,).

    Each step solves the linearised problem: the configuration nearest q_ref in the metric
    diag(1 / inverse_weight2) whose linearised TCP is the target, damped by `damping`
    (relative to the trace of J W^-1 J^T). A joint that would pass a limit is held at it,
    and a chain point that would come nearer the tank than `point_required` is held at that
    distance (a linearised row, at most CLEARANCE_ROWS of them), and the step solved again
    (an active set, rebuilt every step). A step that would turn a joint by more than
    MAX_STEP_RAD is shortened. A fixed number of steps from q_ref, so the result is a
    continuous function of target and reference (where a joint reaches its limit, or a
    point its distance, both choices give the same answer).

    work = `refine_scratch`: cos_sin (10, 2), R (3, 3), frames (K, 6) axis and origin of
    each joint operation, points (13, 3), C (M_ROWS + 13, 10) the step's rows (TCP, points
    held) then each chain point's distance gradient at M_ROWS + point, A (M_ROWS, M_ROWS),
    values (4, 13): the rows' wanted changes, right-hand sides and solution, and each
    point's wanted distance change (inf: not watched), q_new (10,), rows (CLEARANCE_ROWS,)
    the points held, flags (2, 13): joints free this step, rows kept by the solve.
    """
    free, inverse_weight2, lower, upper, independent_of_joint = refine[:5]
    damping, point_required, tank, point_op = refine[6], refine[7], refine[8], refine[11]
    cos_sin, R, frames, points, C, A, values, q_new, rows, flags = work
    active = flags[0]
    for i in range(10):
        q[i] = q_start[i]
    for _ in range(iterations):
        _walk(q, ops, z_top, independent_of_joint, cos_sin, R, frames, points, C)
        error2 = 0.0
        for r in range(3):
            values[0, r] = target[r] - points[12, r]
            error2 += values[0, r] ** 2
        if stop_ft > 0.0 and error2 <= stop_ft * stop_ft:
            break
        # Chain points near their tank distance: their gradient, for rows the step may need.
        watched = False
        for k in range(13):
            values[3, k] = math.inf
            if point_required[k] == -math.inf:
                continue
            distance, nx, ny, nz = _tank_normal(
                points[k, 0], points[k, 1], points[k, 2], tank[0], tank[1], tank[2]
            )
            if distance - point_required[k] >= CLEARANCE_BAND_FT:
                continue
            watched = True
            values[3, k] = point_required[k] - distance
            g = M_ROWS + k
            for i in range(10):
                C[g, i] = 0.0
            for o in range(point_op[k]):
                j = int(ops[o, OP_JOINT])
                if int(ops[o, OP_KIND]) == TRANS_Z or j < 0 or independent_of_joint[j] >= 10:
                    continue
                dx = points[k, 0] - frames[o, 3]
                dy = points[k, 1] - frames[o, 4]
                dz = points[k, 2] - frames[o, 5]
                # n . (axis x (p - origin))
                C[g, independent_of_joint[j]] += (
                    nx * (frames[o, 1] * dz - frames[o, 2] * dy)
                    + ny * (frames[o, 2] * dx - frames[o, 0] * dz)
                    + nz * (frames[o, 0] * dy - frames[o, 1] * dx)
                )
        n_rows = 0
        for i in range(10):
            active[i] = free[i]
            q_new[i] = q[i]
        for _try in range(ACTIVE_SET_TRIES):
            m = 3 + n_rows
            for r in range(m):
                s = values[0, r]
                for i in range(10):
                    if active[i]:
                        s += C[r, i] * (q[i] - q_ref[i])
                    elif free[i]:
                        s -= C[r, i] * (q_new[i] - q[i])  # held at a limit this step
                values[1, r] = s
            trace = 0.0
            for r in range(m):
                for c in range(r + 1):
                    s = 0.0
                    for i in range(10):
                        if active[i]:
                            s += C[r, i] * inverse_weight2[i] * C[c, i]
                    A[r, c] = s
                    A[c, r] = s
                if r < 3:
                    trace += A[r, r]
            mu2 = damping * trace / 3.0 + 1e-300
            for r in range(m):
                A[r, r] += mu2
            _solve_rows(A, values, flags, m)
            passed = False
            for i in range(10):
                if active[i]:
                    step = 0.0
                    for r in range(m):
                        step += C[r, i] * values[2, r]
                    q_new[i] = q_ref[i] + inverse_weight2[i] * step
                    if q_new[i] < lower[i] or q_new[i] > upper[i]:
                        q_new[i] = min(max(q_new[i], lower[i]), upper[i])
                        active[i] = False
                        passed = True
            added = False
            for k in range(13 if watched else 0):
                if values[3, k] == math.inf or n_rows == CLEARANCE_ROWS:
                    continue
                held = False
                for r in range(n_rows):
                    held = held or rows[r] == k
                if held:
                    continue
                change = 0.0  # the linearised change of the point's distance
                for i in range(10):
                    change += C[M_ROWS + k, i] * (q_new[i] - q[i])
                if change < values[3, k]:
                    rows[n_rows] = k
                    values[0, 3 + n_rows] = values[3, k]
                    for i in range(10):
                        C[3 + n_rows, i] = C[M_ROWS + k, i]
                    n_rows += 1
                    added = True
            if not (passed or added):
                break
        largest = 0.0
        for i in range(10):
            largest = max(largest, abs(q_new[i] - q[i]))
        scale = MAX_STEP_RAD / largest if largest > MAX_STEP_RAD else 1.0
        for i in range(10):
            q[i] = q_new[i] if scale == 1.0 else q[i] + scale * (q_new[i] - q[i])


@jit
def _tank_distance(p, radius, dome_center_z, dome_radius):
    """Distance (ft, positive inside) of a point (3,) to the floor, wall and dome."""
    radial = math.sqrt(p[0] * p[0] + p[1] * p[1])
    dz = p[2] - dome_center_z
    dome = dome_radius - math.sqrt(radial * radial + dz * dz)
    return min(p[2], radius - radial, dome)


@jit
def _chain_points(q10, ops, z_top, independent_of_joint, cos_sin, R, points, frames):
    """The 13 chain points (13, 3) ft of the 20 angles that q10 (10,) drives; per joint
    operation k its world axis and origin in frames[k] (6,) (n_ops, 6).

    The walk of `emma.arm._kernels.frames_kernel`, with one cosine and sine per positioning
    joint instead of one per joint: the coupled joints share their angle, so 10 pairs
    serve the 18 rotations (the FK is most of the cost of a raw query). cos_sin (10, 2)
    and R (3, 3) are scratch.
    """
    for i in range(10):
        cos_sin[i, 0] = math.cos(q10[i])
        cos_sin[i, 1] = math.sin(q10[i])
    R[:, :] = 0.0
    R[0, 0] = 1.0
    R[1, 1] = 1.0
    R[2, 2] = 1.0
    px = 0.0
    py = 0.0
    pz = z_top
    points[0, 0] = px
    points[0, 1] = py
    points[0, 2] = pz
    link = 0
    for k in range(ops.shape[0]):
        kind = int(ops[k, OP_KIND])
        if kind == TRANS_Z:
            length = ops[k, OP_LENGTH]
            px += length * R[0, 2]
            py += length * R[1, 2]
            pz += length * R[2, 2]
            link += 1
            points[link, 0] = px
            points[link, 1] = py
            points[link, 2] = pz
            continue
        j = int(ops[k, OP_JOINT])
        if j < 0:
            _rotate(R, kind, ops[k, OP_COS], ops[k, OP_SIN])
            continue
        i = independent_of_joint[j]
        # Rotating about local axis `kind` leaves that column of R unchanged.
        for a in range(3):
            frames[k, a] = R[a, kind]
        frames[k, 3] = px
        frames[k, 4] = py
        frames[k, 5] = pz
        _rotate(R, kind, cos_sin[i, 0], cos_sin[i, 1])


@jit
def _check_one(q10, q20, check, independent_of_joint, cos_sin, R, points, centres, frames):
    """Legality (SPEC section 3) of q10 (10,) whose 20 angles are q20 (1, 20); CHECK_*.

    Writes the chain points (13, 3) and the joint frames (n_ops, 6) (`_chain_points`).
    Obstacles are not handled here (`emma.ik.table_ik` uses the numpy check when the tank has any).
    """
    lower, upper, radii, tank, tank_clearance, pair_reach2, pairs = check[2:]
    _chain_points(q10, check[0], check[1], independent_of_joint, cos_sin, R, points, frames)
    for j in range(20):
        if q20[0, j] < lower[j] - 1e-12 or q20[0, j] > upper[j] + 1e-12:
            return CHECK_LIMITS
    # The mast (link 0) hangs in the riser and is not checked against the tank.
    previous = _tank_distance(points[1], tank[0], tank[1], tank[2])
    for link in range(1, 12):
        current = _tank_distance(points[link + 1], tank[0], tank[1], tank[2])
        if min(previous, current) - radii[link] < tank_clearance:
            return CHECK_TANK
        previous = current
    for link in range(12):
        for a in range(3):
            centres[link, a] = 0.5 * (points[link, a] + points[link + 1, a])
    self_clearance = pair_reach2[-1]
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        dx = centres[i, 0] - centres[j, 0]
        dy = centres[i, 1] - centres[j, 1]
        dz = centres[i, 2] - centres[j, 2]
        # Bounding spheres: when the centres are farther apart than both half lengths,
        # both radii and the clearance together, the links are clear; no exact distance.
        if dx * dx + dy * dy + dz * dz >= pair_reach2[k]:
            continue
        distance = _segment_distance(
            points[i, 0], points[i, 1], points[i, 2],
            points[i + 1, 0], points[i + 1, 1], points[i + 1, 2],
            points[j, 0], points[j, 1], points[j, 2],
            points[j + 1, 0], points[j + 1, 1], points[j + 1, 2],
        )  # fmt: skip
        if distance - radii[i] - radii[j] < self_clearance:
            return CHECK_SELF
    return CHECK_OK


@jit
def reason_code(status, code, raw_code, error, tolerance, refine_on):
    """R_* of one answer from its STATUS_*, CHECK_* of q and of raw, and TCP error (ft)."""
    if status == STATUS_OUTSIDE:
        return R_OUT
    if code != CHECK_OK:
        return R_REFINE_ILLEGAL if refine_on and raw_code == CHECK_OK else R_ILLEGAL
    if error > tolerance:
        if status == STATUS_SEAM:
            return R_SEAM
        return R_PARTIAL if status == STATUS_PARTIAL else R_TOLERANCE
    return R_OK


@jit
def solve_kernel(
    targets,
    mast,
    offset,
    plane,
    refine_on,
    tolerance,
    cells,
    refine,
    check,
    out_q,
    out_raw,
    out_tcp,
    out_error,
    out_status,
    out_reason,
):
    """Table IK of a flat batch: interpolate, refine (when `refine_on`), check.

    targets (N, 3) ft world; mast (N,) rad or (0,) for atan2(y, x) (plane tables); offset
    (N, 10) rad added to the raw q10, or (0, 10); tolerance ft for R_TOLERANCE. Writes
    out_q, out_raw (N, 20) rad, out_tcp (N, 3) ft and out_error (N,) ft of out_q,
    out_status (N,) STATUS_*, out_reason (N,) R_*. Returns the number of outside points;
    they get q = raw = 0 and the caller answers them for the nearest reachable point.
    """
    d = cells[0].shape[0]
    n_corners = cells[3].shape[0]
    ops = check[0]
    z_top = check[1]
    independent_of_joint = refine[4]
    iterations, extra_iterations, retry_ft = refine[5], refine[9], refine[10]
    coord = np.empty(d)
    cell_index = np.empty(d, dtype=np.int64)
    u = np.empty(d)
    weights = np.empty(n_corners)
    raw10 = np.empty(10)
    q10 = np.empty(10)
    alt10 = np.empty(10)
    candidate = np.empty(10)
    more = np.empty(10)
    q20 = np.zeros((1, 20))
    points = np.empty((13, 3))
    centres = np.empty((12, 3))
    cos_sin = np.empty((10, 2))
    R = np.empty((3, 3))
    work = _refine_scratch(ops.shape[0])
    frames = work[2]
    # A plane table's refinement holds the mast at the interpolated one. Where the edge
    # layer's corners weigh in, the mast is free too, its weight scaled by their share:
    # out there the arm reaches out of the plane, and the share keeps the answer continuous
    # on the faces with reached cells (share 0: held, as before).
    # A mast whose limits are a whole turn apart (-180 and 180 deg are one pose) turns on
    # past them: it is not held there but wrapped after the refinement.
    layer_free = np.ones(10, dtype=np.bool_)
    layer_weight2 = np.empty(10)
    layer_lower = np.empty(10)
    layer_upper = np.empty(10)
    for i in range(10):
        layer_weight2[i] = refine[1][i]
        layer_lower[i] = refine[2][i]
        layer_upper[i] = refine[3][i]
    mast_turns = refine[3][0] - refine[2][0] >= 2.0 * math.pi - 1e-9
    if mast_turns:
        layer_lower[0] = -math.inf
        layer_upper[0] = math.inf
    layer_refine = (
        layer_free, layer_weight2, layer_lower, layer_upper, refine[4], refine[5], refine[6],
        refine[7], refine[8], refine[9], refine[10], refine[11],
    )  # fmt: skip
    outside = 0
    for n in range(targets.shape[0]):
        target = targets[n]
        if plane:
            coord[0] = math.sqrt(target[0] * target[0] + target[1] * target[1])
            coord[1] = target[2]
        else:
            for a in range(d):
                coord[a] = target[a]
        status, used = _interpolate_one(coord, cells, not plane, 0, cell_index, u, weights, raw10)
        out_status[n] = status
        if status != STATUS_OUTSIDE and _beyond_reached(cells, cell_index, u):
            out_status[n] = STATUS_EXTRAPOLATED
        if status == STATUS_OUTSIDE:
            outside += 1
            out_q[n, :] = 0.0
            out_raw[n, :] = 0.0
            out_tcp[n, :] = 0.0
            out_error[n] = math.inf
            out_reason[n] = R_OUT
            continue
        _place(raw10, target, n, plane, mast, offset)
        if not refine_on:
            q10[:] = raw10
            _expand(q10, independent_of_joint, q20)
            code = _check_one(
                q10, q20, check, independent_of_joint, cos_sin, R, points, centres, frames
            )
            error = _distance(points[12], target)
            tcp_x, tcp_y, tcp_z = points[12, 0], points[12, 1], points[12, 2]
        tried = used
        attempt = 0
        while refine_on:
            # Attempt 0 refines the interpolation; in a seam cell whose branch gives no
            # legal, converged answer, each further attempt the next branch of the cell.
            source = raw10
            if attempt > 0:
                used = _interpolate_one(
                    coord, cells, not plane, tried, cell_index, u, weights, alt10
                )[1]
                if used == 0:
                    break
                tried |= used
                _place(alt10, target, n, plane, mast, offset)
                source = alt10
            share = _layer_share(cells, cell_index, weights) if plane else 0.0
            layer_weight2[0] = share * refine[1][0]
            _refine_cell(
                share, mast_turns, target, source, source, iterations, 0.0, refine,
                layer_refine, ops, z_top, work, candidate,
            )  # fmt: skip
            _expand(candidate, independent_of_joint, q20)
            c_code = _check_one(
                candidate, q20, check, independent_of_joint, cos_sin, R, points, centres, frames
            )
            c_error = _distance(points[12], target)
            if c_error > retry_ft and extra_iterations > 0:
                # Still far from the target (a start far from it: a seam cell's branch, a
                # partial cell's lone corner): more steps, until converged or the cap.
                _refine_cell(
                    share, mast_turns, target, source, candidate, extra_iterations,
                    CONVERGED_FT, refine, layer_refine, ops, z_top, work, more,
                )  # fmt: skip
                candidate[:] = more
                _expand(candidate, independent_of_joint, q20)
                c_code = _check_one(
                    candidate, q20, check, independent_of_joint, cos_sin, R, points, centres, frames
                )
                c_error = _distance(points[12], target)
            good = c_code == CHECK_OK and c_error <= retry_ft
            if attempt == 0 or good:
                q10[:] = candidate
                if attempt > 0:
                    raw10[:] = alt10
                code, error = c_code, c_error
                tcp_x, tcp_y, tcp_z = points[12, 0], points[12, 1], points[12, 2]
            if good or status != STATUS_SEAM:
                break
            attempt += 1
        _expand(q10, independent_of_joint, q20)
        out_q[n, :] = q20[0]
        out_tcp[n, 0] = tcp_x
        out_tcp[n, 1] = tcp_y
        out_tcp[n, 2] = tcp_z
        out_error[n] = error
        _expand(raw10, independent_of_joint, q20)
        out_raw[n, :] = q20[0]
        raw_code = CHECK_OK
        if code != CHECK_OK and refine_on:
            raw_code = _check_one(
                raw10, q20, check, independent_of_joint, cos_sin, R, points, centres, frames
            )
        out_reason[n] = reason_code(status, code, raw_code, error, tolerance, refine_on)
    return outside


@jit
def _beyond_reached(cells, cell_index, u):
    """Whether the point at local coordinates u (d,) of the cell at cell_index (d,) lies
    beyond the hull of the corners the table reached (it is interpolated with the edge
    layer's corners there)."""
    strides, pattern_of, hull_h, directions, reached_pattern = (
        cells[2],
        cells[4],
        cells[5],
        cells[6],
        cells[10],
    )
    cell = 0
    for a in range(cell_index.shape[0]):
        cell += cell_index[a] * strides[a, 0]
    reached = reached_pattern[cell]
    if reached == pattern_of[cell]:
        return False
    if reached == 0:
        return True
    for k in range(directions.shape[0]):
        s = 0.0
        for a in range(u.shape[0]):
            s += directions[k, a] * u[a]
        if s > hull_h[reached, k] + EPS:
            return True
    return False


@jit
def _layer_share(cells, cell_index, weights):
    """The share of a point's interpolation weights (2^d,) (as `_interpolate_one` leaves
    them) that falls on the edge layer's corners of the cell at cell_index (d,): 0 in a cell
    of reached corners and on a face the cell shares with one, 1 at a layer node."""
    strides, pattern_of, reached_pattern = cells[2], cells[4], cells[10]
    cell = 0
    for a in range(cell_index.shape[0]):
        cell += cell_index[a] * strides[a, 0]
    layer = pattern_of[cell] & ~reached_pattern[cell]
    total = 0.0
    share = 0.0
    for k in range(weights.shape[0]):
        total += weights[k]
        if (layer >> k) & 1:
            share += weights[k]
    return share / total if total > 0.0 else 0.0


@jit
def _place(raw10, target, n, plane, mast, offset):
    """A raw q10 (10,) for target n: a plane table's mast turned to the target's azimuth
    (or mast[n]) from the interpolated one (0 but near the edge layer: see `emma.ik.table_ik`), the
    offset added (see `solve_kernel`)."""
    if plane:
        raw10[0] += mast[n] if mast.shape[0] else math.atan2(target[1], target[0])
        if raw10[0] < -math.pi or raw10[0] > math.pi:
            raw10[0] = _wrap(raw10[0])  # an edge layer's turn past the mast's limits
    if offset.shape[0]:
        for j in range(10):
            raw10[j] += offset[n, j]


@jit
def _distance(p, target):
    """Distance (ft) between two points (3,)."""
    s = 0.0
    for r in range(3):
        s += (p[r] - target[r]) ** 2
    return math.sqrt(s)


@jit
def nearest_on_pieces_kernel(coords, segments, boxes, out):
    """Nearest point out (N, d) to each of coords (N, d) on the segments (S, 2, d) and the
    boxes (B, 2, d) (lower and upper corner), measuring every piece (`emma.ik.table_ik`'s
    `_nearest_on_pieces`); the first of equally near pieces wins, segments first."""
    d = coords.shape[1]
    best = np.empty(d)
    candidate = np.empty(d)
    for n in range(coords.shape[0]):
        nearest2 = math.inf
        for k in range(segments.shape[0] + boxes.shape[0]):
            if k < segments.shape[0]:
                length2 = 0.0
                along = 0.0
                for a in range(d):
                    ab = segments[k, 1, a] - segments[k, 0, a]
                    length2 += ab * ab
                    along += (coords[n, a] - segments[k, 0, a]) * ab
                t = min(max(along / length2, 0.0), 1.0) if length2 > 0.0 else 0.0
                for a in range(d):
                    candidate[a] = segments[k, 0, a] + t * (segments[k, 1, a] - segments[k, 0, a])
            else:
                box = k - segments.shape[0]
                for a in range(d):
                    lo = min(boxes[box, 0, a], boxes[box, 1, a])
                    hi = max(boxes[box, 0, a], boxes[box, 1, a])
                    candidate[a] = min(max(coords[n, a], lo), hi)
            distance2 = 0.0
            for a in range(d):
                distance2 += (candidate[a] - coords[n, a]) ** 2
            if distance2 < nearest2:
                nearest2 = distance2
                best[:] = candidate
        out[n, :] = best


NOT_REACHED, REACHED_BY_CONTINUATION, REACHED_BY_SEARCH = 0, 1, 2
"""How `extend_kernel` answered a target beyond the reached region."""

CONTINUATION_STEPS = 8
"""Equal steps of the continuation from the hull to the target (a fixed number, so the
answer is a continuous function of the target)."""

CONTINUATION_ITERATIONS = 4
"""Refinement steps per continuation step (the last one: until converged, at most the
refine bundle's extra_iterations more)."""

SEARCH_STEP_FT = 0.25
"""Longest move of the intermediate target in one step of the nearest-point search (ft)."""

SEARCH_MIN_STEP_FT = 1e-4
"""The search stops when a step this short gives no legal progress (ft)."""

SEARCH_STEPS = 400
"""Steps of each march of the search at most (kept or halved)."""

SEARCH_ITERATIONS = 2
"""Refinement steps per step of the search (towards the step's start)."""

SLIDE_UNTIL_FT = 1e-2
POLISH_UNTIL_FT = 1e-2
"""The first two marches of the search hand over to the next, less damped one this near
the target (ft): the damped steps that move near the singular configurations at the edge of
reach converge slowly."""

INSIDE_FT = 0.003
"""How far inside the edge of reach an unreachable target's nearest point is named (ft; at
0.001 ft a nearest point the coarse test table names by the riser was not answered again,
the continuation to it taking another way and stopping 0.0015 ft short)."""


@jit
def extend_kernel(
    targets,
    starts,
    start_q10,
    exact_ft,
    refine,
    slide,
    polish,
    check,
    out_q10,
    out_tcp,
    out_how,
):
    """Answers beyond the reached region: continuation from answered points, then a search
    for the nearest point where that does not reach.

    Per target n (3,) ft, from start_q10[n] (10,) rad, a legal configuration whose TCP is
    starts[n] (3,) ft: CONTINUATION_STEPS equal steps of the target along the segment
    from starts[n], each refined (`refine` bundle as in `solve_kernel`) from the previous
    step's configuration towards the step's goal and checked for legality; a fixed sequence
    of continuous steps, so where every step is legal the answer is a continuous function
    of the target (and its start). Where a step is not legal or the last does not come
    within exact_ft (ft), two marches (`_march`) from the last legal step move the TCP
    towards the target while it gets nearer legally: the first refined by the `slide`
    bundle (damped enough to move near the singular configurations at the edge of reach,
    sliding along the joint limits and the tank), then by the less damped `polish`, then by
    `refine` itself; a target still not reached is unreachable, and the point found is
    moved INSIDE_FT back inside along the outward normal (where the IK answers it again).
    Writes the configuration out_q10 (N, 10), its TCP out_tcp (N, 3) (the target, or the
    nearest point found) and out_how (N,) int8: REACHED_BY_CONTINUATION or REACHED_BY_SEARCH
    (within exact_ft of the target), else NOT_REACHED.
    """
    ops = check[0]
    z_top = check[1]
    independent_of_joint = refine[4]
    extra_iterations = refine[9]
    work = _refine_scratch(ops.shape[0])
    frames = work[2]
    q10 = np.empty(10)
    candidate = np.empty(10)
    more = np.empty(10)
    tcp = np.empty(3)
    goal = np.empty(3)
    q20 = np.zeros((1, 20))
    points = np.empty((13, 3))
    centres = np.empty((12, 3))
    cos_sin = np.empty((10, 2))
    R = np.empty((3, 3))
    scratch = (candidate, goal, q20, points, centres, cos_sin, R, work)
    for n in range(targets.shape[0]):
        target = targets[n]
        q10[:] = start_q10[n]
        tcp[:] = starts[n]
        for k in range(1, CONTINUATION_STEPS + 1):
            share = k / CONTINUATION_STEPS
            for r in range(3):
                goal[r] = starts[n, r] + share * (target[r] - starts[n, r])
            _refine_one(
                goal, q10, q10, CONTINUATION_ITERATIONS, CONVERGED_FT, refine, ops, z_top,
                work, candidate,
            )  # fmt: skip
            if k == CONTINUATION_STEPS:
                _refine_one(
                    goal, q10, candidate, extra_iterations, CONVERGED_FT, refine, ops, z_top,
                    work, more,
                )  # fmt: skip
                candidate[:] = more
            _expand(candidate, independent_of_joint, q20)
            code = _check_one(
                candidate, q20, check, independent_of_joint, cos_sin, R, points, centres, frames
            )
            if code != CHECK_OK:
                break
            q10[:] = candidate
            tcp[:] = points[12]
        distance = _distance(tcp, target)
        out_how[n] = REACHED_BY_CONTINUATION if distance <= exact_ft else REACHED_BY_SEARCH
        if distance > exact_ft:
            until = max(exact_ft, SLIDE_UNTIL_FT)
            distance = _march(target, q10, tcp, until, slide, check, scratch)
        if distance > exact_ft:
            until = max(exact_ft, POLISH_UNTIL_FT)
            distance = _march(target, q10, tcp, until, polish, check, scratch)
        if distance > exact_ft:
            distance = _march(target, q10, tcp, exact_ft, refine, check, scratch)
        if distance > exact_ft:
            # The nearest point found lies on the edge of reach, where a target is reached
            # only by configurations that refinement finds ill-conditioned: step back
            # inside, along the outward normal (target - nearest), so that the point the
            # answer names is one that the IK answers again.
            for r in range(3):
                goal[r] = tcp[r] + INSIDE_FT * (tcp[r] - target[r]) / distance
            _refine_one(
                goal, q10, q10, extra_iterations, CONVERGED_FT, refine, ops, z_top, work,
                candidate,
            )  # fmt: skip
            _expand(candidate, independent_of_joint, q20)
            code = _check_one(
                candidate, q20, check, independent_of_joint, cos_sin, R, points, centres, frames
            )
            if code == CHECK_OK and _distance(points[12], goal) <= exact_ft:
                q10[:] = candidate
                tcp[:] = points[12]
        out_q10[n, :] = q10
        out_tcp[n, :] = tcp
        if distance > exact_ft:
            out_how[n] = NOT_REACHED


@jit
def _march(target, q10, tcp, exact_ft, refine, check, scratch):
    """Move the TCP tcp (3,) of the legal q10 (10,) towards target (3,), in place; returns
    the distance left (ft). Each step aims at most SEARCH_STEP_FT nearer, takes
    SEARCH_ITERATIONS refinement steps from and towards the step's start, and is kept when
    legal and nearer, else halved; SEARCH_STEPS at most (see `extend_kernel`)."""
    candidate, goal, q20, points, centres, cos_sin, R, work = scratch
    ops = check[0]
    z_top = check[1]
    independent_of_joint = refine[4]
    frames = work[2]
    distance = _distance(tcp, target)
    step = SEARCH_STEP_FT
    for _ in range(SEARCH_STEPS):
        if distance <= exact_ft or step < SEARCH_MIN_STEP_FT:
            break
        share = min(1.0, step / distance)
        for r in range(3):
            goal[r] = tcp[r] + share * (target[r] - tcp[r])
        _refine_one(
            goal, q10, q10, SEARCH_ITERATIONS, CONVERGED_FT, refine, ops, z_top, work, candidate
        )
        _expand(candidate, independent_of_joint, q20)
        code = _check_one(
            candidate, q20, check, independent_of_joint, cos_sin, R, points, centres, frames
        )
        nearer = _distance(points[12], target)
        if code == CHECK_OK and nearer < distance:
            q10[:] = candidate
            tcp[:] = points[12]
            distance = nearer
            step = min(2.0 * step, SEARCH_STEP_FT)
        else:
            step *= 0.5
    return distance


def _parallel(function: Callable[..., Any]) -> Callable[..., Any]:
    """Compile with numba's threads (parallel=True), cached; the plain function without."""
    return jit(function, parallel=True)


CHUNK = 4096
"""Targets per thread task in `solve_kernel_parallel`."""


@_parallel
def solve_kernel_parallel(
    targets,
    mast,
    offset,
    plane,
    refine_on,
    tolerance,
    cells,
    refine,
    check,
    out_q,
    out_raw,
    out_tcp,
    out_error,
    out_status,
    out_reason,
):
    """`solve_kernel` over chunks of CHUNK targets spread over numba's threads."""
    n = targets.shape[0]
    chunks = (n + CHUNK - 1) // CHUNK
    outside = 0
    for c in prange(chunks):
        lo = c * CHUNK
        hi = min(lo + CHUNK, n)
        outside += solve_kernel(
            targets[lo:hi],
            mast[lo:hi] if mast.shape[0] else mast,
            offset[lo:hi] if offset.shape[0] else offset,
            plane,
            refine_on,
            tolerance,
            cells,
            refine,
            check,
            out_q[lo:hi],
            out_raw[lo:hi],
            out_tcp[lo:hi],
            out_error[lo:hi],
            out_status[lo:hi],
            out_reason[lo:hi],
        )
    return outside
