"""Compiled loops of the table IK (numba): cell interpolation, refinement, result checks.

`solve_kernel` runs the three steps for a flat batch of targets in one call and writes into
arrays the caller allocated, like the chain kernels of `emma._kernels` (whose rotation and
segment distance it reuses; its chain walks take one cosine and sine per positioning joint,
since the coupled joints share their angles); `solve_kernel_parallel` splits a large batch
over threads.
`emma.ik` holds the numpy versions of the same steps, used when EMMA_NUMBA=0; tests check
both agree.

Cells. A grid of `d` axes (2 or 3) has cells between neighbouring nodes; corner `k` of a
cell sits at offset `(k >> a) & 1` along axis `a`. A cell's *pattern* has bit `k` set when
corner `k` is reached. The reached part of a cell is the convex hull of its reached
corners; a point `u` (local coordinates in [0, 1]^d) lies in it when `a . u <= h[pattern, a]`
for every direction `a` of {-1, 0, 1}^d (the facet normals of every hull of cube corners in
up to 3-D are among them; `h` is the support function of the reached corners).

Argument bundles (tuples, built once by `emma.ik.TableIK`):
cells = (axes (d, L) ft padded, axis_len (d,), strides (d, 2) cell and node strides,
corner_offsets (2^d,), pattern (cells,), hull_h (patterns, D), directions (D, d),
node_q10 (nodes, 10) rad);
refine = (free (10,) bool, inverse_weight2 (10,), lower (10,), upper (10,) rad,
independent_of_joint (20,), iterations, damping);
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

from emma._kernels import (
    _NJIT,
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

STATUS_FULL, STATUS_PARTIAL, STATUS_OUTSIDE = 0, 1, 2
"""Where a point lies: a cell with all corners reached, a partial cell, or neither."""

CHECK_OK, CHECK_LIMITS, CHECK_TANK, CHECK_SELF = 0, 1, 2, 3
"""Why a configuration is not legal (0: it is)."""

R_OK, R_OUT, R_ILLEGAL, R_REFINE_ILLEGAL, R_PARTIAL, R_TOLERANCE = range(6)
"""Reason codes of an IK answer (the strings are `emma.ik.REASONS`, in this order)."""

EPS = 1e-9
"""Slack of the cell tests, in cell units: points on a cell's edge belong to it."""


@jit
def _wrap(angle):
    """The angle in [-pi, pi) (rad), like numpy's remainder(angle + pi, 2 pi) - pi."""
    return angle - 2.0 * math.pi * math.floor((angle + math.pi) / (2.0 * math.pi))


@jit
def _interpolate_one(coord, cells, wrap_mast, cell_index, u, weights, out_q10):
    """Raw q10 of one point from grid coordinates `coord` (d,); returns its STATUS_*.

    cell_index (d,), u (d,), weights (2^d,) are scratch; out_q10 (10,) is 0 when outside.
    """
    axes, axis_len, strides, corner_offsets, pattern_of, hull_h, directions, node_q10 = cells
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
            return STATUS_OUTSIDE
        cell_index[a] = lo
        u[a] = min(max(t, 0.0), 1.0)
    cell = 0
    base = 0
    for a in range(d):
        cell += cell_index[a] * strides[a, 0]
        base += cell_index[a] * strides[a, 1]
    pattern = pattern_of[cell]
    if pattern == 0:
        return STATUS_OUTSIDE
    full = pattern == (1 << n_corners) - 1
    for k in range(0 if full else directions.shape[0]):  # a full cell holds its square
        s = 0.0
        for a in range(d):
            s += directions[k, a] * u[a]
        if s > hull_h[pattern, k] + EPS:
            return STATUS_OUTSIDE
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
    return STATUS_FULL if full else STATUS_PARTIAL


@jit
def interpolate_kernel(coords, cells, wrap_mast, out_q10, out_status):
    """Raw q10 (N, 10) and STATUS_* (N,) of grid coordinates (N, d) (ft)."""
    d = coords.shape[1]
    cell_index = np.empty(d, dtype=np.int64)
    u = np.empty(d)
    weights = np.empty(cells[3].shape[0])
    for n in range(coords.shape[0]):
        out_status[n] = _interpolate_one(
            coords[n], cells, wrap_mast, cell_index, u, weights, out_q10[n]
        )


@jit
def _solve3(A, b, x):
    """x <- A^-1 b for a symmetric positive semi-definite 3 x 3 A (explicit adjugate)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if not det > 0.0:  # no joint left to move (all held at limits): no step
        x[0] = 0.0
        x[1] = 0.0
        x[2] = 0.0
        return
    c10 = A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]
    c11 = A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
    c12 = A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]
    c20 = A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]
    c21 = A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]
    c22 = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    x[0] = (c00 * b[0] + c10 * b[1] + c20 * b[2]) / det
    x[1] = (c01 * b[0] + c11 * b[1] + c21 * b[2]) / det
    x[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det


@jit
def _expand(q10, independent_of_joint, q20):
    """q20 (1, 20) <- the 20 joint angles of q10 (10,), gripper closed."""
    for j in range(20):
        i = independent_of_joint[j]
        q20[0, j] = q10[i] if i < 10 else 0.0


@jit
def _tcp_jacobian(q10, ops, z_top, independent_of_joint, cos_sin, R, axes, origins, tcp, J):
    """TCP (3,) ft and d TCP / d q10 (3, 10) ft/rad of the 20 angles that q10 drives.

    The walk of `emma._kernels.jacobian_kernel` with one cosine and sine per positioning
    joint, summing the columns of coupled joints (a coupled input moves all its joints).
    cos_sin (10, 2), R (3, 3), axes and origins (K, 3) are scratch.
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
    for k in range(ops.shape[0]):
        kind = int(ops[k, OP_KIND])
        if kind == TRANS_Z:
            length = ops[k, OP_LENGTH]
            px += length * R[0, 2]
            py += length * R[1, 2]
            pz += length * R[2, 2]
            continue
        j = int(ops[k, OP_JOINT])
        if j < 0:
            _rotate(R, kind, ops[k, OP_COS], ops[k, OP_SIN])
            continue
        i = independent_of_joint[j]
        # Rotating about local axis `kind` leaves that column of R unchanged.
        for a in range(3):
            axes[k, a] = R[a, kind]
        origins[k, 0] = px
        origins[k, 1] = py
        origins[k, 2] = pz
        _rotate(R, kind, cos_sin[i, 0], cos_sin[i, 1])
    tcp[0] = px
    tcp[1] = py
    tcp[2] = pz
    J[:, :] = 0.0
    for k in range(ops.shape[0]):
        j = int(ops[k, OP_JOINT])
        if int(ops[k, OP_KIND]) == TRANS_Z or j < 0:
            continue
        i = independent_of_joint[j]
        if i >= 10:
            continue
        dx = px - origins[k, 0]
        dy = py - origins[k, 1]
        dz = pz - origins[k, 2]
        J[0, i] += axes[k, 1] * dz - axes[k, 2] * dy
        J[1, i] += axes[k, 2] * dx - axes[k, 0] * dz
        J[2, i] += axes[k, 0] * dy - axes[k, 1] * dx


ACTIVE_SET_TRIES = 4
"""Re-solves per refinement step after joints that would pass a limit are held at it."""


@jit
def _refine_one(target, q_ref, refine, ops, z_top, scratch, J, A, rhs, y, q):
    """Damped Gauss-Newton projection of the reference q_ref (10,) onto the target (3,).

    Each step solves the linearised problem: the configuration nearest q_ref in the metric
    diag(1 / inverse_weight2) whose linearised TCP is the target, damped by `damping`
    (relative to the trace of J W^-1 J^T). A joint that would pass a limit is held at it
    and the step solved again without it (an active set, rebuilt every step). A fixed
    number of steps from q_ref, so the result is a continuous function of target and
    reference (where a joint reaches its limit, both choices give the same answer).
    Writes q (10,); scratch = (cos_sin, R, axes, origins, tcp, active, q_new).
    """
    free, inverse_weight2, lower, upper, independent_of_joint, iterations, damping = refine
    cos_sin, R, axes, origins, tcp, active, q_new = scratch
    for i in range(10):
        q[i] = q_ref[i]
    for _ in range(iterations):
        _tcp_jacobian(q, ops, z_top, independent_of_joint, cos_sin, R, axes, origins, tcp, J)
        for i in range(10):
            active[i] = free[i]
            q_new[i] = q[i]
        for _try in range(ACTIVE_SET_TRIES):
            for r in range(3):
                s = target[r] - tcp[r]
                for i in range(10):
                    if active[i]:
                        s += J[r, i] * (q[i] - q_ref[i])
                    elif free[i]:
                        s -= J[r, i] * (q_new[i] - q[i])  # held at a limit this step
                rhs[r] = s
            trace = 0.0
            for r in range(3):
                for c in range(3):
                    s = 0.0
                    for i in range(10):
                        if active[i]:
                            s += J[r, i] * inverse_weight2[i] * J[c, i]
                    A[r, c] = s
                trace += A[r, r]
            mu2 = damping * trace / 3.0 + 1e-300
            for r in range(3):
                A[r, r] += mu2
            _solve3(A, rhs, y)
            passed = False
            for i in range(10):
                if active[i]:
                    step = inverse_weight2[i] * (J[0, i] * y[0] + J[1, i] * y[1] + J[2, i] * y[2])
                    q_new[i] = q_ref[i] + step
                    if q_new[i] < lower[i] or q_new[i] > upper[i]:
                        q_new[i] = min(max(q_new[i], lower[i]), upper[i])
                        active[i] = False
                        passed = True
            if not passed:
                break
        for i in range(10):
            q[i] = q_new[i]


@jit
def _tank_distance(p, radius, dome_center_z, dome_radius):
    """Distance (ft, positive inside) of a point (3,) to the floor, wall and dome."""
    radial = math.sqrt(p[0] * p[0] + p[1] * p[1])
    dz = p[2] - dome_center_z
    dome = dome_radius - math.sqrt(radial * radial + dz * dz)
    return min(p[2], radius - radial, dome)


@jit
def _chain_points(q10, check, independent_of_joint, cos_sin, R, points):
    """The 13 chain points (13, 3) ft of the 20 angles that q10 (10,) drives.

    The walk of `emma._kernels.frames_kernel`, with one cosine and sine per positioning
    joint instead of one per joint: the coupled joints share their angle, so 10 pairs
    serve the 18 rotations (the FK is most of the cost of a raw query). cos_sin (10, 2)
    and R (3, 3) are scratch.
    """
    ops, z_top = check[0], check[1]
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
        else:
            i = independent_of_joint[j]
            _rotate(R, kind, cos_sin[i, 0], cos_sin[i, 1])


@jit
def _check_one(q10, q20, check, independent_of_joint, cos_sin, R, points, centres):
    """Legality (SPEC section 3) of q10 (10,) whose 20 angles are q20 (1, 20); CHECK_*.

    Writes the chain points (13, 3). Obstacles are not handled here (`emma.ik` uses the
    numpy check when the tank has any).
    """
    lower, upper, radii, tank, tank_clearance, pair_reach2, pairs = check[2:]
    _chain_points(q10, check, independent_of_joint, cos_sin, R, points)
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
    coord = np.empty(d)
    cell_index = np.empty(d, dtype=np.int64)
    u = np.empty(d)
    weights = np.empty(n_corners)
    raw10 = np.empty(10)
    q10 = np.empty(10)
    q20 = np.zeros((1, 20))
    J = np.empty((3, 10))
    A = np.empty((3, 3))
    rhs = np.empty(3)
    y = np.empty(3)
    points = np.empty((13, 3))
    centres = np.empty((12, 3))
    cos_sin = np.empty((10, 2))
    R = np.empty((3, 3))
    scratch = (
        cos_sin,
        R,
        np.empty((ops.shape[0], 3)),
        np.empty((ops.shape[0], 3)),
        np.empty(3),
        np.empty(10, dtype=np.bool_),
        np.empty(10),
    )
    outside = 0
    for n in range(targets.shape[0]):
        target = targets[n]
        if plane:
            coord[0] = math.sqrt(target[0] * target[0] + target[1] * target[1])
            coord[1] = target[2]
        else:
            for a in range(d):
                coord[a] = target[a]
        status = _interpolate_one(coord, cells, not plane, cell_index, u, weights, raw10)
        out_status[n] = status
        if status == STATUS_OUTSIDE:
            outside += 1
            out_q[n, :] = 0.0
            out_raw[n, :] = 0.0
            out_tcp[n, :] = 0.0
            out_error[n] = math.inf
            out_reason[n] = R_OUT
            continue
        if plane:
            raw10[0] = mast[n] if mast.shape[0] else math.atan2(target[1], target[0])
        if offset.shape[0]:
            for j in range(10):
                raw10[j] += offset[n, j]
        if refine_on:
            _refine_one(target, raw10, refine, ops, z_top, scratch, J, A, rhs, y, q10)
        else:
            q10[:] = raw10
        _expand(raw10, independent_of_joint, q20)
        out_raw[n, :] = q20[0]
        _expand(q10, independent_of_joint, q20)
        out_q[n, :] = q20[0]
        code = _check_one(q10, q20, check, independent_of_joint, cos_sin, R, points, centres)
        error = 0.0
        for r in range(3):
            out_tcp[n, r] = points[12, r]
            error += (points[12, r] - target[r]) ** 2
        error = math.sqrt(error)
        out_error[n] = error
        raw_code = CHECK_OK
        if code != CHECK_OK and refine_on:
            _expand(raw10, independent_of_joint, q20)
            raw_code = _check_one(
                raw10, q20, check, independent_of_joint, cos_sin, R, points, centres
            )
        out_reason[n] = reason_code(status, code, raw_code, error, tolerance, refine_on)
    return outside


def _parallel(function: Callable[..., Any]) -> Callable[..., Any]:
    """Compile with numba's threads (parallel=True), cached; the plain function without."""
    if _NJIT is None:
        return function
    return _NJIT(cache=True, nogil=True, parallel=True)(function)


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
