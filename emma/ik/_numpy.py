"""The IK's steps in numpy, for when numba is off (`EMMA_NUMBA=0`): the same as the kernels."""

from __future__ import annotations

from typing import Any

import numpy as np

from emma.arm._kernels import ROT_X, ROT_Y, ROT_Z, TRANS_Z
from emma.arm.clearance import clearance_from_points
from emma.arm.kinematics import chain_ops, tcp_and_jacobian, wrap_angle
from emma.arm.model import Model
from emma.arm.spec import INDEPENDENT_OF_JOINT, N_POINTS, N_POSITIONING
from emma.ik._ik_kernels import (
    ACTIVE_SET_TRIES,
    CHECK_LIMITS,
    CHECK_OK,
    CHECK_SELF,
    CHECK_TANK,
    CLEARANCE_BAND_FT,
    CLEARANCE_ROWS,
    EPS,
    MAX_STEP_RAD,
    PIVOT_SHARE,
    STATUS_FULL,
    STATUS_OUTSIDE,
    STATUS_PARTIAL,
    STATUS_SEAM,
)
from emma.ik.cells import _Cells, _corner_unit

# ------------------------------------------------------------------ numpy versions


def _locate_numpy(cells: _Cells, coords: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per grid coordinate `(N, d)`: its cell's index along each axis `(N, d)`, its local
    coordinates in the cell `(N, d)` and whether it lies in the grid `(N,)`."""
    n, d = coords.shape
    index = np.empty((n, d), dtype=np.int64)
    u = np.empty((n, d))
    inside = np.ones(n, dtype=bool)
    for a in range(d):
        length = int(cells.axis_len[a])
        axis = cells.axes[a, :length]
        c = np.clip(np.searchsorted(axis, coords[:, a], side="right") - 1, 0, length - 2)
        t = (coords[:, a] - axis[c]) / (axis[c + 1] - axis[c])
        inside &= (t >= -EPS) & (t <= 1.0 + EPS)
        index[:, a] = c
        u[:, a] = np.clip(t, 0.0, 1.0)
    return index, u, inside


def _beyond_numpy(cells: _Cells, coords: np.ndarray) -> np.ndarray:
    """Numpy version of `_ik_kernels._beyond_reached` for grid coordinates `(N, d)`
    (meaningful where they lie in the cells)."""
    index, u, _ = _locate_numpy(cells, coords)
    cell = index @ cells.strides[:, 0]
    reached = cells.reached_pattern[cell]
    out_of_hull = ~np.all(u @ cells.directions.T <= cells.hull_h[reached] + EPS, axis=1)
    return (reached != cells.pattern[cell]) & out_of_hull


def _corner_weights(u: np.ndarray) -> np.ndarray:
    """The bilinear (trilinear) weights `(N, 2^d)` of each cell corner at local
    coordinates u `(N, d)`."""
    unit = _corner_unit(u.shape[1])
    return np.prod(np.where(unit[None] > 0, u[:, None, :], 1.0 - u[:, None, :]), axis=2)


def _interpolate_numpy(
    cells: _Cells, coords: np.ndarray, wrap_mast: bool, skip: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Numpy version of `_ik_kernels.interpolate_kernel` (and `_interpolate_one`'s skip:
    `(N,)` corner patterns a seam cell's answer may not use): (q10 (N, 10), status (N,),
    the pattern of corners interpolated (N,), 0 when none is left, and the edge layer's
    corners' share of the interpolation (N,), `_ik_kernels._layer_share`)."""
    n, d = coords.shape
    index, u, inside = _locate_numpy(cells, coords)
    cell = index @ cells.strides[:, 0]
    base = index @ cells.strides[:, 1]
    pattern = np.where(inside, cells.pattern[cell], 0)
    inside &= pattern != 0
    inside &= np.all(u @ cells.directions.T <= cells.hull_h[pattern] + EPS, axis=1)
    bits = np.arange(2**d)
    weights = _corner_weights(u) * ((pattern[:, None] >> bits) & 1)
    # A seam cell: only the branch of the corner of largest weight (the first of equals)
    # among the reached corners not skipped.
    skip = np.zeros(n, dtype=np.int64) if skip is None else skip
    seam = inside & cells.seam[cell]
    candidate = (((pattern & ~skip)[:, None] >> bits) & 1).astype(bool)
    anchor = np.argmax(np.where(candidate, weights, -1.0), axis=1)
    used = np.where(seam, cells.branch[cell, anchor] & ~skip, pattern)
    used = np.where(candidate.any(axis=1), used, 0)
    corner_reached = (used[:, None] >> bits) & 1
    weights = weights * corner_reached
    total = weights.sum(axis=1, keepdims=True)
    used = np.where(total[:, 0] > 0, used, 0)
    weights = weights / np.where(total > 0, total, 1.0)
    layer = cells.pattern[cell] & ~cells.reached_pattern[cell]
    share = (weights * ((layer[:, None] >> bits) & 1)).sum(axis=1)
    corner_q = cells.node_q10[base[:, None] + cells.corner_offsets[None, :]]  # (N, 2^d, 10)
    if wrap_mast:
        first = np.argmax(corner_reached, axis=1)
        reference = corner_q[np.arange(n), first, 0][:, None]
        corner_q = corner_q.copy()
        corner_q[..., 0] = reference + wrap_angle(corner_q[..., 0] - reference)
    q10 = np.einsum("nk,nkj->nj", weights, corner_q)
    if wrap_mast:
        q10[:, 0] = wrap_angle(q10[:, 0])
    full = (1 << 2**d) - 1
    status = np.where(pattern == full, STATUS_FULL, STATUS_PARTIAL)
    status = np.where(seam, STATUS_SEAM, status)
    status = np.where(inside, status, STATUS_OUTSIDE).astype(np.int8)
    q10[~inside] = 0.0
    return q10, status, np.where(inside, used, 0), np.where(inside, share, 0.0)


def _turned(mast: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
    """A plane table's interpolated mast (0 but near the edge layer) turned to the
    azimuth, wrapped where it passes +-pi (see `_ik_kernels._place`)."""
    turned = mast + azimuth
    beyond = (turned < -np.pi) | (turned > np.pi)
    turned[beyond] = wrap_angle(turned[beyond])
    return turned


def _refine_numpy(
    model: Model,
    targets: np.ndarray,
    q_ref: np.ndarray,
    refine: tuple[Any, ...],
    q_start: np.ndarray | None = None,
    iterations: int | None = None,
    stop_ft: float = 0.0,
    layer_share: np.ndarray | None = None,
) -> np.ndarray:
    """Numpy version of `_ik_kernels._refine_one` over a batch: refined q10 `(N, 10)`.

    From q_start (default q_ref), `iterations` steps (default the refine bundle's), fewer
    for a target whose TCP error reaches stop_ft (0: all steps). layer_share `(N,)`: where
    it is above 0, the mast is free, its weight scaled by it, and a mast whose limits are a
    whole turn apart turns past them and is wrapped (`solve_kernel`'s edge cells).
    """
    free1, weight1, lower1, upper1, _, fixed, damping, point_required, tank = refine[:9]
    steps = fixed if iterations is None else iterations
    q = (q_ref if q_start is None else q_start).copy()
    free_of = np.broadcast_to(free1, q.shape).copy()
    weight_of = np.broadcast_to(weight1, q.shape).copy()
    lower_of = np.broadcast_to(lower1, q.shape).copy()
    upper_of = np.broadcast_to(upper1, q.shape).copy()
    layer = np.zeros(len(q), dtype=bool) if layer_share is None else layer_share > 0.0
    turns = bool(upper1[0] - lower1[0] >= 2.0 * np.pi - 1e-9)
    free_of[layer, 0] = True
    if layer_share is not None:
        weight_of[layer, 0] *= layer_share[layer]
    if turns:
        lower_of[layer, 0], upper_of[layer, 0] = -np.inf, np.inf
        # A start wrapped after an earlier refinement: back near the reference.
        q[layer, 0] = q_ref[layer, 0] + wrap_angle(q[layer, 0] - q_ref[layer, 0])
    watched = np.flatnonzero(point_required > -np.inf)  # chain points held off the tank
    required = point_required[watched]
    going = np.arange(len(q))
    n_rows = 3 + CLEARANCE_ROWS
    for _ in range(steps):
        tcp, J = tcp_and_jacobian(model.arm, model.expand(q[going]))
        error = targets[going] - tcp
        if stop_ft > 0:
            keep = np.einsum("nr,nr->n", error, error) > stop_ft**2
            going, tcp, J, error = going[keep], tcp[keep], J[keep], error[keep]
        if not len(going):
            break
        qg, ref = q[going], q_ref[going]
        free, inverse_weight2 = free_of[going], weight_of[going]
        lower, upper = lower_of[going], upper_of[going]
        n = len(going)
        distance, normal = _tank_normal_numpy(
            model.chain_points(model.expand(qg))[:, watched], tank
        )
        near = distance - required < CLEARANCE_BAND_FT  # (n, P)
        gap = required - distance
        G = np.zeros((n, len(watched), N_POSITIONING))
        some = np.flatnonzero(near.any(axis=1))
        if len(some):
            point_jacobians = _chain_jacobians_numpy(model, qg[some])[:, watched]
            G[some] = np.einsum("npr,npri->npi", normal[some], point_jacobians)
        C = np.zeros((n, n_rows, N_POSITIONING))  # TCP rows, then the points held
        C[:, :3] = J
        b = np.zeros((n, n_rows))
        b[:, :3] = error
        held_points = np.zeros((n, len(watched)), dtype=bool)
        count = np.zeros(n, dtype=np.int64)
        active = free.copy()
        q_new = qg.copy()
        for _try in range(ACTIVE_SET_TRIES):
            held = free & ~active  # joints held at a limit this step
            Ca = C * active[:, None, :]
            rhs = b + np.einsum("nri,ni->nr", Ca, qg - ref)
            rhs -= np.einsum("nri,ni->nr", C * held[:, None, :], q_new - qg)
            A = np.einsum("nri,ni,nci->nrc", Ca, inverse_weight2, Ca)
            mu2 = damping * np.trace(A[:, :3, :3], axis1=1, axis2=2) / 3.0 + 1e-300
            A += mu2[:, None, None] * np.eye(n_rows)
            y = _solve_rows_numpy(A, rhs)
            proposal = ref + inverse_weight2 * np.einsum("nri,nr->ni", Ca, y)
            q_new = np.where(active, np.clip(proposal, lower, upper), q_new)
            passed = active & ((proposal < lower) | (proposal > upper))
            active &= ~passed
            # Points the step would bring too near the tank join, in order, while rows last.
            change = np.einsum("npi,ni->np", G, q_new - qg)
            violated = near & ~held_points & (change < gap)
            rank = count[:, None] + np.cumsum(violated, axis=1) - 1
            take = violated & (rank < CLEARANCE_ROWS)
            sample, point = np.nonzero(take)
            C[sample, 3 + rank[sample, point]] = G[sample, point]
            b[sample, 3 + rank[sample, point]] = gap[sample, point]
            held_points |= take
            count += take.sum(axis=1)
            if not (passed.any() or take.any()):
                break
        largest = np.abs(q_new - qg).max(axis=1)
        scale = np.where(largest > MAX_STEP_RAD, MAX_STEP_RAD / np.maximum(largest, 1e-300), 1.0)
        q[going] = np.where(scale[:, None] == 1.0, q_new, qg + scale[:, None] * (q_new - qg))
    if turns:
        q[layer, 0] = wrap_angle(q[layer, 0])
    return q


def _solve_rows_numpy(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Numpy version of `_ik_kernels._solve_rows` over a batch: A `(n, m, m)`, b `(n, m)`."""
    n, m = b.shape
    L = np.zeros_like(A)
    kept = np.ones((n, m), dtype=bool)
    for r in range(m):
        for c in range(r + 1):
            s = A[:, r, c] - np.einsum("nk,nk->n", L[:, r, :c], L[:, c, :c])
            if c < r:
                L[:, r, c] = np.where(kept[:, c], s / np.where(kept[:, c], L[:, c, c], 1.0), 0.0)
            else:
                good = (s > 0.0) & ((r < 3) | (s > PIVOT_SHARE * A[:, r, r]))
                kept[:, r] = good
                L[:, r, r] = np.sqrt(np.where(good, s, 1.0))
                L[~good, r, : r + 1] = 0.0
    x = np.zeros((n, m))
    diagonal = np.where(kept, np.einsum("nii->ni", L), 1.0)
    for r in range(m):
        s = b[:, r] - np.einsum("nk,nk->n", L[:, r, :r], x[:, :r])
        x[:, r] = np.where(kept[:, r], s / diagonal[:, r], 0.0)
    for r in range(m - 1, -1, -1):
        s = x[:, r] - np.einsum("nk,nk->n", L[:, r + 1 :, r], x[:, r + 1 :])
        x[:, r] = np.where(kept[:, r], s / diagonal[:, r], 0.0)
    return x


def _tank_normal_numpy(points: np.ndarray, tank: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numpy version of `_ik_kernels._tank_normal` for points `(..., 3)`: distances `(...)`
    (ft) to the nearest of floor, wall and dome and the unit directions away from it."""
    radial = np.hypot(points[..., 0], points[..., 1])
    dz = points[..., 2] - tank[1]
    rho = np.hypot(radial, dz)
    distances = np.stack([points[..., 2], tank[0] - radial, tank[2] - rho], axis=-1)
    distances[..., 1] = np.where(radial > 0, distances[..., 1], np.inf)
    distances[..., 2] = np.where(rho > 0, distances[..., 2], np.inf)
    nearest = np.argmin(distances, axis=-1)
    safe_radial, safe_rho = np.where(radial > 0, radial, 1.0), np.where(rho > 0, rho, 1.0)
    floor = np.broadcast_to([0.0, 0.0, 1.0], points.shape)
    wall = np.stack([-points[..., 0], -points[..., 1], 0.0 * radial], -1) / safe_radial[..., None]
    dome = -np.stack([points[..., 0], points[..., 1], dz], -1) / safe_rho[..., None]
    normal = np.choose(nearest[..., None], [floor, wall, dome])
    return np.take_along_axis(distances, nearest[..., None], -1)[..., 0], normal


def _chain_jacobians_numpy(model: Model, q10: np.ndarray) -> np.ndarray:
    """d (chain point) / d q10 `(N, 13, 3, 10)` (ft/rad) for configurations q10 `(N, 10)`:
    the numpy walk of `_ik_kernels._walk` and `_point_jacobian`."""
    ops = chain_ops(model.arm)
    n = len(q10)
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    p = np.zeros((n, 3))
    p[:, 2] = ops.z_top
    jac = np.zeros((n, N_POINTS, 3, N_POSITIONING))
    joints: list[tuple[int, np.ndarray, np.ndarray]] = []  # (input, axis, origin)
    cos, sin = np.cos(q10), np.sin(q10)
    point = 0
    for kind_f, joint_f, c_f, s_f, length in ops.table:
        kind, joint = int(kind_f), int(joint_f)
        if kind == TRANS_Z:
            p = p + length * R[:, :, 2]
            point += 1
            for i, axis, origin in joints:
                jac[:, point, :, i] += np.cross(axis, p - origin)
            continue
        c: np.ndarray | float = c_f
        s: np.ndarray | float = s_f
        if joint >= 0:
            i = int(_INDEPENDENT_OF_JOINT[joint])
            if i >= N_POSITIONING:
                continue  # the jaws turn no chain link
            joints.append((i, R[:, :, kind].copy(), p.copy()))
            c, s = cos[:, i], sin[:, i]
        a, b = _MIXED[kind]
        column_a = R[:, :, a].copy()
        R[:, :, a] = (c * column_a.T + s * R[:, :, b].T).T
        R[:, :, b] = (c * R[:, :, b].T - s * column_a.T).T
    return jac


# The two columns that a right-multiplied rotation about local x, y or z mixes (cyclic):
# R · Rot(angle) turns column a into c a + s b and column b into c b - s a.
_MIXED = {ROT_X: (1, 2), ROT_Y: (2, 0), ROT_Z: (0, 1)}


def _check_numpy(model: Model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numpy version of `_ik_kernels._check_one` over a batch: (tcp (N, 3), code (N,))."""
    points = model.chain_points(q)
    c = clearance_from_points(model, points)
    code = np.full(len(q), CHECK_OK, dtype=np.int8)
    code[c.self_ft < model.arm.self_clearance_ft] = CHECK_SELF
    code[c.tank_ft < model.arm.tank_clearance_ft] = CHECK_TANK
    code[~model.within_limits(q)] = CHECK_LIMITS
    return points[:, -1], code


_INDEPENDENT_OF_JOINT = np.array(INDEPENDENT_OF_JOINT, dtype=np.int64)
