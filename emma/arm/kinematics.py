"""Forward kinematics and the TCP Jacobian, vectorised with the batch shape leading.

The chain (SPEC section 3), each link translating along its own local +z:

    Trans(0, 0, z_top) · Rz(mast) · Rx(180°) · Tz(mast) · [Ry(h_k) · Tz(stage)] × 3
    · [Ry(p4_i) · Rx(y4_i) · Tz(2.5)] × 3 · [Ry(p5_i) · Rx(y5_i) · Tz(1.5)] × 3
    · Rz(wrist_roll) · Ry(wrist_pitch) · Tz(wrist) · Tz(gripper)

Chain points: 0 actuation package, 1 mast end, 2-4 stage ends, 5-7 stage-4 segment ends,
8-10 stage-5 segment ends, 11 wrist end, 12 TCP. Link k runs from point k to point k + 1.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from emma.arm import _kernels
from emma.arm._kernels import (
    OP_COS,
    OP_JOINT,
    OP_KIND,
    OP_LENGTH,
    OP_SIN,
    ROT_X,
    ROT_Y,
    ROT_Z,
    TRANS_Z,
)
from emma.arm.spec import (
    INDEPENDENT_OF_JOINT,
    N_JOINTS,
    N_LINKS,
    N_POINTS,
    N_POSITIONING,
    ArmConfig,
)
from emma.validate import as_angles


class ChainOps(NamedTuple):
    """The chain as elementary operations, the form the kernels walk.

    table: (K, 5) rows of (kind, joint, cos, sin, length): kind is ROT_X, ROT_Y, ROT_Z or
    TRANS_Z; joint the joint index of a rotation, -1 for a constant one (then cos and sin
    are its own); length in feet for TRANS_Z.
    """

    table: np.ndarray
    z_top: float

    @property
    def kind(self) -> np.ndarray:
        return self.table[:, OP_KIND].astype(np.int64)

    @property
    def joint(self) -> np.ndarray:
        return self.table[:, OP_JOINT].astype(np.int64)


_OPS_CACHE: dict[int, tuple[ArmConfig, ChainOps]] = {}


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles in [-pi, pi) (rad): a joint change the short way round (the mast's -180 and
    180 deg are one pose)."""
    return np.remainder(angle + np.pi, 2.0 * np.pi) - np.pi


def chain_ops(arm: ArmConfig) -> ChainOps:
    """The operation list of the arm's chain, cached per configuration object.

    Cached by identity, not by value: hashing a whole ArmConfig costs more than a scalar FK.
    """
    entry = _OPS_CACHE.get(id(arm))
    if entry is not None and entry[0] is arm:
        return entry[1]
    ops = _build_chain_ops(arm)
    if len(_OPS_CACHE) > 64:
        _OPS_CACHE.clear()
    _OPS_CACHE[id(arm)] = (arm, ops)
    return ops


def _build_chain_ops(arm: ArmConfig) -> ChainOps:
    ops: list[tuple[int, int, float]] = [(ROT_Z, 0, 0.0), (ROT_X, -1, math.pi)]
    ops.append((TRANS_Z, -1, arm.mast_length_ft))
    for k, stage_length in enumerate(arm.stage_lengths_ft):
        ops += [(ROT_Y, 1 + k, 0.0), (TRANS_Z, -1, stage_length)]
    for i in range(3):
        ops += [(ROT_Y, 4 + 2 * i, 0.0), (ROT_X, 5 + 2 * i, 0.0)]
        ops.append((TRANS_Z, -1, arm.stage4_segment_length_ft))
    for i in range(3):
        ops += [(ROT_Y, 10 + 2 * i, 0.0), (ROT_X, 11 + 2 * i, 0.0)]
        ops.append((TRANS_Z, -1, arm.stage5_segment_length_ft))
    ops += [(ROT_Z, 16, 0.0), (ROT_Y, 17, 0.0), (TRANS_Z, -1, arm.wrist_length_ft)]
    ops.append((TRANS_Z, -1, arm.gripper_length_ft))
    table = np.zeros((len(ops), 5))
    for k, (kind, joint, value) in enumerate(ops):
        table[k, OP_KIND] = kind
        table[k, OP_JOINT] = joint
        if kind == TRANS_Z:
            table[k, OP_LENGTH] = value
        else:
            # The constant half turn is exact: cos = -1, sin = 0 (not 1.2e-16).
            table[k, OP_COS] = round(math.cos(value), 15)
            table[k, OP_SIN] = round(math.sin(value), 15)
    table.flags.writeable = False
    assert int((table[:, OP_KIND] == TRANS_Z).sum()) == N_LINKS
    return ChainOps(table, arm.z_top_ft)


# ------------------------------------------------------------------ numpy versions


# The two columns that a right-multiplied rotation about local x, y or z mixes, in cyclic
# order: R · Rot_k(angle) turns col_a into c col_a + s col_b and col_b into c col_b - s col_a.
_MIXED_COLUMNS = {ROT_X: (1, 2), ROT_Y: (2, 0), ROT_Z: (0, 1)}


_NUMPY_CHUNK = 4096
"""Configurations per numpy pass: the working arrays stay in cache (2.7x faster at 100k)."""

_Walk = tuple[np.ndarray, np.ndarray | None, np.ndarray | None]


def _walk_numpy(ops: ChainOps, q: np.ndarray, want_rotations: bool, want_jacobian: bool) -> _Walk:
    """Numpy walk of the chain over a flat batch q (N, 20), the kernels' fallback.

    Returns points (N, 13, 3), rotations (N, 12, 3, 3) or None, d TCP / d q (N, 3, 20) or
    None.
    """
    if len(q) <= _NUMPY_CHUNK:
        return _walk_numpy_chunk(ops, q, want_rotations, want_jacobian)
    parts = [
        _walk_numpy_chunk(ops, q[start : start + _NUMPY_CHUNK], want_rotations, want_jacobian)
        for start in range(0, len(q), _NUMPY_CHUNK)
    ]
    points, rotations, jac = zip(*parts, strict=True)
    return (
        np.concatenate(points),
        np.concatenate(rotations) if want_rotations else None,
        np.concatenate(jac) if want_jacobian else None,
    )


def _walk_numpy_chunk(
    ops: ChainOps, q: np.ndarray, want_rotations: bool, want_jacobian: bool
) -> _Walk:
    """`_walk_numpy` of one chunk. The batch is the last axis inside (R is (3, 3, N)), so
    that every update works on contiguous rows of N numbers."""
    n = q.shape[0]
    R = np.zeros((3, 3, n))
    R[0, 0] = R[1, 1] = R[2, 2] = 1.0
    p = np.zeros((3, n))
    p[2] = ops.z_top
    points = np.empty((N_POINTS, 3, n))
    points[0] = p
    rotations = np.empty((N_LINKS, 3, 3, n)) if want_rotations else None
    axes = np.zeros((N_JOINTS, 3, n)) if want_jacobian else None
    origins = np.zeros((N_JOINTS, 3, n)) if want_jacobian else None
    q_t = q.T
    cos_q, sin_q = np.cos(q_t), np.sin(q_t)
    link = 0
    for k in range(len(ops.table)):
        kind = int(ops.table[k, OP_KIND])
        if kind == TRANS_Z:
            if rotations is not None:
                rotations[link] = R
            p = p + ops.table[k, OP_LENGTH] * R[:, 2]
            link += 1
            points[link] = p
            continue
        j = int(ops.table[k, OP_JOINT])
        if j < 0:
            c, s = ops.table[k, OP_COS], ops.table[k, OP_SIN]
        else:
            c, s = cos_q[j], sin_q[j]
            if axes is not None and origins is not None:
                axes[j] = R[:, kind]
                origins[j] = p
        a, b = _MIXED_COLUMNS[kind]
        col_a = R[:, a].copy()
        R[:, a] = c * col_a + s * R[:, b]
        R[:, b] = c * R[:, b] - s * col_a
    jac = None
    if axes is not None and origins is not None:
        jac = np.cross(axes, points[-1] - origins, axis=1).transpose(2, 1, 0)
    return (
        points.transpose(2, 0, 1),
        None if rotations is None else rotations.transpose(3, 0, 1, 2),
        jac,
    )


# ------------------------------------------------------------------ public functions


def _flat(q: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    q = as_angles(q, (N_JOINTS,), "q")
    batch = q.shape[:-1]
    return np.ascontiguousarray(q.reshape(-1, N_JOINTS)), batch


def tcp(arm: ArmConfig, q: np.ndarray) -> np.ndarray:
    """TCP position `(..., 3)` in feet for `q` `(..., 20)` in radians."""
    flat, batch = _flat(q)
    ops = chain_ops(arm)
    if _kernels.AVAILABLE:
        out = np.empty((flat.shape[0], 3))
        _kernels.tcp_kernel(flat, ops.table, ops.z_top, out)
    else:
        out = _walk_numpy(ops, flat, False, False)[0][:, -1]
    return out.reshape(*batch, 3)


def _frames(arm: ArmConfig, q: np.ndarray, want_rotations: bool) -> tuple[np.ndarray, np.ndarray]:
    flat, batch = _flat(q)
    ops = chain_ops(arm)
    n = flat.shape[0]
    if _kernels.AVAILABLE:
        points = np.empty((n, N_POINTS, 3))
        rotations = np.empty((n if want_rotations else 0, N_LINKS, 3, 3))
        _kernels.frames_kernel(
            flat,
            ops.table,
            ops.z_top,
            points,
            rotations,
        )
    else:
        points, maybe_rotations, _ = _walk_numpy(ops, flat, want_rotations, False)
        rotations = maybe_rotations if maybe_rotations is not None else np.empty((0, N_LINKS, 3, 3))
    points = points.reshape(*batch, N_POINTS, 3)
    if want_rotations:
        rotations = rotations.reshape(*batch, N_LINKS, 3, 3)
    return points, rotations


def chain_points(arm: ArmConfig, q: np.ndarray) -> np.ndarray:
    """The 13 chain points `(..., 13, 3)` in feet for `q` `(..., 20)` in radians."""
    return _frames(arm, q, want_rotations=False)[0]


def link_frames(arm: ArmConfig, q: np.ndarray) -> np.ndarray:
    """`T_world_link` for the 12 links `(..., 12, 4, 4)`: origin at the link's start point,
    local z along the link (the frame after the joint rotations that precede it)."""
    points, rotations = _frames(arm, q, want_rotations=True)
    T = np.zeros((*points.shape[:-2], N_LINKS, 4, 4))
    T[..., :3, :3] = rotations
    T[..., :3, 3] = points[..., :-1, :]
    T[..., 3, 3] = 1.0
    return T


def tcp_frame(arm: ArmConfig, q: np.ndarray) -> np.ndarray:
    """`T_world_tcp` `(..., 4, 4)`: the gripper link's orientation, placed at the TCP."""
    points, rotations = _frames(arm, q, want_rotations=True)
    T = np.zeros((*points.shape[:-2], 4, 4))
    T[..., :3, :3] = rotations[..., -1, :, :]
    T[..., :3, 3] = points[..., -1, :]
    T[..., 3, 3] = 1.0
    return T


# Column of each joint's derivative: all 20 (the full Jacobian) or the positioning joints.
_FULL_COLUMNS = np.arange(N_JOINTS, dtype=np.int64)
_POSITIONING_COLUMNS = np.array(
    [i if i < N_POSITIONING else -1 for i in INDEPENDENT_OF_JOINT], dtype=np.int64
)
# (20, 10): the same coupling as a matrix, for the numpy path.
_POSITIONING_SUM = np.zeros((N_JOINTS, N_POSITIONING))
_POSITIONING_SUM[_POSITIONING_COLUMNS >= 0, _POSITIONING_COLUMNS[_POSITIONING_COLUMNS >= 0]] = 1.0
for _array in (_FULL_COLUMNS, _POSITIONING_COLUMNS, _POSITIONING_SUM):
    _array.flags.writeable = False


def _tcp_and_jacobian(
    arm: ArmConfig, q: np.ndarray, columns: np.ndarray, n_columns: int
) -> tuple[np.ndarray, np.ndarray]:
    flat, batch = _flat(q)
    ops = chain_ops(arm)
    n = flat.shape[0]
    if _kernels.AVAILABLE:
        position = np.empty((n, 3))
        jac = np.empty((n, 3, n_columns))
        _kernels.jacobian_kernel(flat, ops.table, ops.z_top, columns, position, jac)
    else:
        points, _, maybe_jac = _walk_numpy(ops, flat, False, True)
        assert maybe_jac is not None
        position = points[:, -1]
        jac = maybe_jac if n_columns == N_JOINTS else maybe_jac @ _POSITIONING_SUM
    return position.reshape(*batch, 3), jac.reshape(*batch, 3, n_columns)


def tcp_and_full_jacobian(arm: ArmConfig, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """TCP `(..., 3)` and d TCP / d q for each of the 20 joints `(..., 3, 20)` (ft/rad)."""
    return _tcp_and_jacobian(arm, q, _FULL_COLUMNS, N_JOINTS)


def tcp_and_jacobian(arm: ArmConfig, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """TCP `(..., 3)` and d TCP / d (10 positioning joints) `(..., 3, 10)` (ft/rad).

    A coupled input moves all its joints, so its column is the sum of theirs.
    """
    return _tcp_and_jacobian(arm, q, _POSITIONING_COLUMNS, N_POSITIONING)


def jacobian(arm: ArmConfig, q: np.ndarray) -> np.ndarray:
    """d TCP / d (10 positioning joints) `(..., 3, 10)` in ft/rad."""
    return tcp_and_jacobian(arm, q)[1]


def damped_pinv(J: np.ndarray, damping: float) -> np.ndarray:
    """The damped pseudo-inverse J^T (J J^T + damping^2 I)^-1 of a batch `(N, k, n)`."""
    Jt = np.swapaxes(J, -1, -2)
    return Jt @ np.linalg.inv(J @ Jt + damping**2 * np.eye(J.shape[-2]))
