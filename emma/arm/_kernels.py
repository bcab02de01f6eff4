"""Compiled loops over the kinematic chain and the capsule distances (numba).

The chain is a list of elementary operations (rotate about local x, y or z by a joint or a
constant angle; translate along local z and record a chain point), built from the arm's
configuration by `emma.arm.kinematics.chain_ops`. Every kernel takes the batch flat, `(N, 20)`,
and writes into arrays the caller allocated. `emma.arm.kinematics` and `emma.arm.clearance` hold
the pure-numpy versions of the same loops; tests check both agree.

Set EMMA_NUMBA=0 to run without numba (the numpy versions are used).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np

ROT_X, ROT_Y, ROT_Z, TRANS_Z = 0, 1, 2, 3


def _numba_njit() -> Callable[..., Any] | None:
    if os.environ.get("EMMA_NUMBA", "1") == "0":
        return None
    try:
        from numba import njit
    except ImportError:  # pragma: no cover - numba is a dependency; this is the fallback
        return None
    return njit


_NJIT = _numba_njit()
AVAILABLE = _NJIT is not None
"""True when the compiled kernels run; False means the numpy versions are used."""


_DISPATCHERS: list[Any] = []
"""Every compiled kernel of the package (numba dispatchers), for `specializations`."""


def jit(function: Callable[..., Any], *, parallel: bool = False) -> Callable[..., Any]:
    """Compile with numba, cached on disk, GIL released while it runs (with numba's
    threads when `parallel`); the plain function when numba is off."""
    if _NJIT is None:
        return function
    options: dict[str, Any] = {"cache": True, "nogil": True}
    if parallel:
        options["parallel"] = True
    dispatcher = _NJIT(**options)(function)
    _DISPATCHERS.append(dispatcher)
    return dispatcher


def specializations() -> int:
    """How many (kernel, argument types) pairs this process has compiled or loaded from the
    disk cache. It grows only on a call with types not seen before: after the warm-up
    (`emma.control.warmup`), a command that makes it grow waited for a compile."""
    return sum(len(dispatcher.overloads) for dispatcher in _DISPATCHERS)


@jit
def _rotate(R: np.ndarray, kind: int, c: float, s: float) -> None:
    """R <- R · Rot_kind(angle) with c, s its cosine and sine (right-multiplication)."""
    if kind == ROT_X:
        for r in range(3):
            y = R[r, 1]
            z = R[r, 2]
            R[r, 1] = c * y + s * z
            R[r, 2] = -s * y + c * z
    elif kind == ROT_Y:
        for r in range(3):
            x = R[r, 0]
            z = R[r, 2]
            R[r, 0] = c * x - s * z
            R[r, 2] = s * x + c * z
    else:
        for r in range(3):
            x = R[r, 0]
            y = R[r, 1]
            R[r, 0] = c * x + s * y
            R[r, 1] = -s * x + c * y


# Columns of the operation table `ops` (K, 5) that every chain kernel walks.
OP_KIND, OP_JOINT, OP_COS, OP_SIN, OP_LENGTH = 0, 1, 2, 3, 4


@jit
def _cos_sin(q: np.ndarray, n: int, ops: np.ndarray, k: int) -> tuple[float, float]:
    j = int(ops[k, OP_JOINT])
    if j < 0:
        return ops[k, OP_COS], ops[k, OP_SIN]
    a = q[n, j]
    return math.cos(a), math.sin(a)


@jit
def all_finite(values: np.ndarray) -> bool:
    """True when no element of a flat float array is NaN or infinite."""
    for v in values:  # noqa: SIM110 (numba compiles the loop, not a generator)
        if not math.isfinite(v):
            return False
    return True


@jit
def tcp_kernel(q, ops, z_top, out):
    """TCP only: q (N, 20) -> out (N, 3)."""
    R = np.empty((3, 3))
    for n in range(q.shape[0]):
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
                px += ops[k, OP_LENGTH] * R[0, 2]
                py += ops[k, OP_LENGTH] * R[1, 2]
                pz += ops[k, OP_LENGTH] * R[2, 2]
            else:
                c, s = _cos_sin(q, n, ops, k)
                _rotate(R, kind, c, s)
        out[n, 0] = px
        out[n, 1] = py
        out[n, 2] = pz


@jit
def frames_kernel(q, ops, z_top, points, rotations):
    """Chain points and link rotations: q (N, 20) -> points (N, 13, 3), rotations (N, 12, 3, 3).

    `rotations` may have zero rows (shape (0, 12, 3, 3)) when only points are wanted.
    """
    R = np.empty((3, 3))
    want_rotations = rotations.shape[0] > 0
    for n in range(q.shape[0]):
        R[:, :] = 0.0
        R[0, 0] = 1.0
        R[1, 1] = 1.0
        R[2, 2] = 1.0
        px = 0.0
        py = 0.0
        pz = z_top
        points[n, 0, 0] = px
        points[n, 0, 1] = py
        points[n, 0, 2] = pz
        link = 0
        for k in range(ops.shape[0]):
            kind = int(ops[k, OP_KIND])
            if kind == TRANS_Z:
                if want_rotations:
                    rotations[n, link, :, :] = R
                px += ops[k, OP_LENGTH] * R[0, 2]
                py += ops[k, OP_LENGTH] * R[1, 2]
                pz += ops[k, OP_LENGTH] * R[2, 2]
                link += 1
                points[n, link, 0] = px
                points[n, link, 1] = py
                points[n, link, 2] = pz
            else:
                c, s = _cos_sin(q, n, ops, k)
                _rotate(R, kind, c, s)


@jit
def jacobian_kernel(q, ops, z_top, columns, tcp, jac):
    """TCP and its derivatives: tcp (N, 3), jac (N, 3, C) with C columns.

    columns (20,) int: the column each joint's derivative adds into, -1 for none; identity
    for d TCP / d q, the coupling for the positioning joints (a coupled input moves all its
    joints, so its column is the sum of theirs).
    """
    R = np.empty((3, 3))
    n_joints = q.shape[1]
    axes = np.zeros((n_joints, 3))
    origins = np.zeros((n_joints, 3))
    for n in range(q.shape[0]):
        R[:, :] = 0.0
        R[0, 0] = 1.0
        R[1, 1] = 1.0
        R[2, 2] = 1.0
        px = 0.0
        py = 0.0
        pz = z_top
        axes[:, :] = 0.0
        for k in range(ops.shape[0]):
            kind = int(ops[k, OP_KIND])
            if kind == TRANS_Z:
                px += ops[k, OP_LENGTH] * R[0, 2]
                py += ops[k, OP_LENGTH] * R[1, 2]
                pz += ops[k, OP_LENGTH] * R[2, 2]
            else:
                j = int(ops[k, OP_JOINT])
                if j >= 0:
                    # Rotating about local axis `kind` leaves that column of R unchanged.
                    axes[j, 0] = R[0, kind]
                    axes[j, 1] = R[1, kind]
                    axes[j, 2] = R[2, kind]
                    origins[j, 0] = px
                    origins[j, 1] = py
                    origins[j, 2] = pz
                c, s = _cos_sin(q, n, ops, k)
                _rotate(R, kind, c, s)
        tcp[n, 0] = px
        tcp[n, 1] = py
        tcp[n, 2] = pz
        jac[n, :, :] = 0.0
        for j in range(n_joints):
            column = columns[j]
            if column < 0:
                continue
            dx = px - origins[j, 0]
            dy = py - origins[j, 1]
            dz = pz - origins[j, 2]
            ax = axes[j, 0]
            ay = axes[j, 1]
            az = axes[j, 2]
            jac[n, 0, column] += ay * dz - az * dy
            jac[n, 1, column] += az * dx - ax * dz
            jac[n, 2, column] += ax * dy - ay * dx


@jit
def _segment_distance(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z):
    """Exact distance between segments [p0, p1] and [q0, q1] (Ericson, RTCD 5.1.9)."""
    return _segment_closest(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z)[0]


@jit
def _segment_closest(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z):
    """`_segment_distance` and the closest points' parameters s on [p0, p1], t on [q0, q1]."""
    dx = p1x - p0x
    dy = p1y - p0y
    dz = p1z - p0z
    ex = q1x - q0x
    ey = q1y - q0y
    ez = q1z - q0z
    rx = p0x - q0x
    ry = p0y - q0y
    rz = p0z - q0z
    a = dx * dx + dy * dy + dz * dz
    e = ex * ex + ey * ey + ez * ez
    f = ex * rx + ey * ry + ez * rz
    eps = 1e-18
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = dx * rx + dy * ry + dz * rz
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = dx * ex + dy * ey + dz * ez
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    wx = rx + s * dx - t * ex
    wy = ry + s * dy - t * ey
    wz = rz + s * dz - t * ez
    return math.sqrt(wx * wx + wy * wy + wz * wz), s, t


@jit
def self_distances_kernel(points, pairs, out):
    """Axis distances of link pairs: points (N, 13, 3), pairs (P, 2) -> out (N, P)."""
    for n in range(points.shape[0]):
        for k in range(pairs.shape[0]):
            i = pairs[k, 0]
            j = pairs[k, 1]
            out[n, k] = _segment_distance(
                points[n, i, 0], points[n, i, 1], points[n, i, 2],
                points[n, i + 1, 0], points[n, i + 1, 1], points[n, i + 1, 2],
                points[n, j, 0], points[n, j, 1], points[n, j, 2],
                points[n, j + 1, 0], points[n, j + 1, 1], points[n, j + 1, 2],
            )  # fmt: skip


# Columns of the tank parameter vector that `clearance_kernel` reads.
TANK_RADIUS, TANK_DOME_CENTER_Z, TANK_DOME_RADIUS, TANK_RISER_RADIUS = 0, 1, 2, 3


@jit
def _point_tank_distance(x, y, z, tank):
    """Distance of a point to the tank's boundary (positive inside) and its surface index.

    Surfaces: 0 floor, 1 wall, 2 dome, 3 riser (the dome under the riser's opening); ties go
    to the lower index, as `numpy.argmin` does.
    """
    radial = math.sqrt(x * x + y * y)
    distance = z
    surface = 0
    wall = tank[TANK_RADIUS] - radial
    if wall < distance:
        distance = wall
        surface = 1
    dz = z - tank[TANK_DOME_CENTER_Z]
    dome = tank[TANK_DOME_RADIUS] - math.sqrt(radial * radial + dz * dz)
    if dome < distance:
        distance = dome
        surface = 2
    if surface == 2 and radial < tank[TANK_RISER_RADIUS]:
        surface = 3
    return distance, surface


@jit
def clearance_kernel(
    points, radii, pairs, tank, tank_ft, tank_link, tank_surface, self_ft, self_pair
):
    """Smallest tank and self clearance per configuration, without obstacles.

    points (N, 13, 3) ft; radii (12,) ft; pairs (P, 2) link pairs; tank (4,) as TANK_*.
    Writes tank_ft, tank_link, tank_surface, self_ft and self_pair (index into pairs), (N,).
    The mast (link 0) is not checked against the tank. A pair whose axes' midpoints are
    farther apart than the current minimum allows is skipped: the result is unchanged, the
    first pair reaching the minimum is reported, as `numpy.argmin` would.
    """
    n_links = radii.shape[0]
    half = np.empty(n_links)
    for n in range(points.shape[0]):
        best = math.inf
        best_link = 1
        best_surface = 0
        start, start_surface = _point_tank_distance(
            points[n, 1, 0], points[n, 1, 1], points[n, 1, 2], tank
        )
        for k in range(1, n_links):
            end, end_surface = _point_tank_distance(
                points[n, k + 1, 0], points[n, k + 1, 1], points[n, k + 1, 2], tank
            )
            # Each surface's distance is concave along a segment: the minimum is at an end.
            if start <= end:
                value = start - radii[k]
                surface = start_surface
            else:
                value = end - radii[k]
                surface = end_surface
            if value < best:
                best = value
                best_link = k
                best_surface = surface
            start = end
            start_surface = end_surface
        tank_ft[n] = best
        tank_link[n] = best_link
        tank_surface[n] = best_surface

        for k in range(n_links):
            dx = points[n, k + 1, 0] - points[n, k, 0]
            dy = points[n, k + 1, 1] - points[n, k, 1]
            dz = points[n, k + 1, 2] - points[n, k, 2]
            half[k] = 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz)
        best = math.inf
        best_pair = 0
        for p in range(pairs.shape[0]):
            i = pairs[p, 0]
            j = pairs[p, 1]
            gap = radii[i] + radii[j]
            mx = 0.5 * (
                points[n, i, 0] + points[n, i + 1, 0] - points[n, j, 0] - points[n, j + 1, 0]
            )
            my = 0.5 * (
                points[n, i, 1] + points[n, i + 1, 1] - points[n, j, 1] - points[n, j + 1, 1]
            )
            mz = 0.5 * (
                points[n, i, 2] + points[n, i + 1, 2] - points[n, j, 2] - points[n, j + 1, 2]
            )
            lower_bound = math.sqrt(mx * mx + my * my + mz * mz) - half[i] - half[j] - gap
            if lower_bound > best + 1e-9:
                continue
            value = _segment_distance(
                points[n, i, 0], points[n, i, 1], points[n, i, 2],
                points[n, i + 1, 0], points[n, i + 1, 1], points[n, i + 1, 2],
                points[n, j, 0], points[n, j, 1], points[n, j, 2],
                points[n, j + 1, 0], points[n, j + 1, 1], points[n, j + 1, 2],
            ) - gap  # fmt: skip
            if value < best:
                best = value
                best_pair = p
        self_ft[n] = best
        self_pair[n] = best_pair
