"""Compiled distances from the arm's capsules to the tank's contents (numba).

The contents are packed by `emma.arm.clearance.world_parameters`:

- objects `(M, 9)`: a cylinder is `(0, ax, ay, az, bx, by, bz, r, 0)` (its axis from a to b,
  flat ends); a box `(1, cx, cy, cz, hx, hy, hz, cos yaw, sin yaw)` (half sizes);
- bounds `(M, 10)`: the centre and radius of a sphere holding each object, then its
  axis-aligned box (low x, y, z, high x, y, z), to skip the objects a link cannot be
  nearer to than the best so far;
- the waste surface: heights `(ny, nx)` on a grid `(x0, y0, spacing, highest)`, each cell split into
  two triangles along its (i, j)-(i+1, j+1) diagonal, and each cell's highest corner.

`world_clearance_kernel` lowers the tank clearance the tank-only kernel found wherever a
link is nearer to an object or to the waste, so the result is the exact minimum over every
surface. Objects are convex: a segment's signed distance to one is convex along it and is
minimised by golden-section search. The waste is exact too: the distance from the segment
to every triangle of the cells that could be nearer than the best so far (a cell is skipped
when its horizontal gap from the segment's box, or the segment's lowest point above the
cell's highest corner, is already at least the best).
"""

from __future__ import annotations

import math

import numpy as np

from emma.arm._kernels import _segment_closest, _segment_distance, jit

CYLINDER, BOX = 0, 1
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_SEARCH_STEPS = 48


@jit
def _object_sdf(obj, x, y, z):
    """Signed distance from a point to one packed object (negative inside)."""
    if obj[0] == CYLINDER:
        ax, ay, az = obj[1], obj[2], obj[3]
        ux, uy, uz = obj[4] - ax, obj[5] - ay, obj[6] - az
        length = math.sqrt(ux * ux + uy * uy + uz * uz)
        ux, uy, uz = ux / length, uy / length, uz / length
        vx, vy, vz = x - ax, y - ay, z - az
        t = vx * ux + vy * uy + vz * uz
        rx, ry, rz = vx - t * ux, vy - t * uy, vz - t * uz
        d0 = math.sqrt(rx * rx + ry * ry + rz * rz) - obj[7]
        d1 = abs(t - 0.5 * length) - 0.5 * length
        outside = math.sqrt(max(d0, 0.0) ** 2 + max(d1, 0.0) ** 2)
        return outside + min(max(d0, d1), 0.0)
    px, py, pz = x - obj[1], y - obj[2], z - obj[3]
    c, s = obj[7], obj[8]
    lx = c * px + s * py  # the point in the box's own axes (turned back by its yaw)
    ly = -s * px + c * py
    d0 = abs(lx) - obj[4]
    d1 = abs(ly) - obj[5]
    d2 = abs(pz) - obj[6]
    outside = math.sqrt(max(d0, 0.0) ** 2 + max(d1, 0.0) ** 2 + max(d2, 0.0) ** 2)
    return outside + min(max(d0, max(d1, d2)), 0.0)


@jit
def _segment_object_distance(obj, ax, ay, az, bx, by, bz):
    """Smallest signed distance from the segment [a, b] to a packed object."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    lo, hi = 0.0, 1.0
    t1 = hi - _GOLDEN * (hi - lo)
    t2 = lo + _GOLDEN * (hi - lo)
    f1 = _object_sdf(obj, ax + t1 * dx, ay + t1 * dy, az + t1 * dz)
    f2 = _object_sdf(obj, ax + t2 * dx, ay + t2 * dy, az + t2 * dz)
    for _ in range(_SEARCH_STEPS):
        if f1 < f2:
            hi = t2
            t2, f2 = t1, f1
            t1 = hi - _GOLDEN * (hi - lo)
            f1 = _object_sdf(obj, ax + t1 * dx, ay + t1 * dy, az + t1 * dz)
        else:
            lo = t1
            t1, f1 = t2, f2
            t2 = lo + _GOLDEN * (hi - lo)
            f2 = _object_sdf(obj, ax + t2 * dx, ay + t2 * dy, az + t2 * dz)
    best = min(f1, f2)
    best = min(best, _object_sdf(obj, ax, ay, az))
    return min(best, _object_sdf(obj, bx, by, bz))


@jit
def _segment_object_fast(obj, bound, ax, ay, az, bx, by, bz, best):
    """The signed distance from the segment [a, b] to an object, or a lower bound of it
    that is at least `best` (then the object cannot be the nearest).

    A cylinder lies inside the capsule round its axis: the distance to that capsule is a
    lower bound, and it is exact when the closest point of the axis is not an end (the
    capsule's nearest point is then on the cylinder's side). Otherwise, and for boxes
    (past their bounding sphere's bound), golden-section search.
    """
    if obj[0] == CYLINDER:
        d, _s, t = _segment_closest(
            ax, ay, az, bx, by, bz, obj[1], obj[2], obj[3], obj[4], obj[5], obj[6]
        )
        lower = d - obj[7]
        if lower >= best:
            return lower
        if 0.0 < t < 1.0 and lower >= 0.0:
            return lower
    else:
        near = _point_segment_distance(bound[0], bound[1], bound[2], ax, ay, az, bx, by, bz)
        if near - bound[3] >= best:
            return near - bound[3]
    return _segment_object_distance(obj, ax, ay, az, bx, by, bz)


@jit
def _point_segment_distance(px, py, pz, ax, ay, az, bx, by, bz):
    dx, dy, dz = bx - ax, by - ay, bz - az
    length2 = dx * dx + dy * dy + dz * dz
    t = 0.0
    if length2 > 0.0:
        t = min(max(((px - ax) * dx + (py - ay) * dy + (pz - az) * dz) / length2, 0.0), 1.0)
    ex, ey, ez = ax + t * dx - px, ay + t * dy - py, az + t * dz - pz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@jit
def _point_triangle_distance(px, py, pz, tri):
    """Distance from a point to a triangle tri (3, 3) (Ericson, closest point on a triangle)."""
    ax, ay, az = tri[0, 0], tri[0, 1], tri[0, 2]
    abx, aby, abz = tri[1, 0] - ax, tri[1, 1] - ay, tri[1, 2] - az
    acx, acy, acz = tri[2, 0] - ax, tri[2, 1] - ay, tri[2, 2] - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return math.sqrt(apx * apx + apy * apy + apz * apz)
    bpx, bpy, bpz = px - tri[1, 0], py - tri[1, 1], pz - tri[1, 2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return math.sqrt(bpx * bpx + bpy * bpy + bpz * bpz)
    cpx, cpy, cpz = px - tri[2, 0], py - tri[2, 1], pz - tri[2, 2]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return math.sqrt(cpx * cpx + cpy * cpy + cpz * cpz)
    vc = d1 * d4 - d3 * d2
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        qx, qy, qz = ax + v * abx, ay + v * aby, az + v * abz
    elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        qx, qy, qz = ax + w * acx, ay + w * acy, az + w * acz
    elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        qx = tri[1, 0] + w * (tri[2, 0] - tri[1, 0])
        qy = tri[1, 1] + w * (tri[2, 1] - tri[1, 1])
        qz = tri[1, 2] + w * (tri[2, 2] - tri[1, 2])
    else:
        denom = 1.0 / (va + vb + vc)
        v = vb * denom
        w = vc * denom
        qx = ax + abx * v + acx * w
        qy = ay + aby * v + acy * w
        qz = az + abz * v + acz * w
    ex, ey, ez = px - qx, py - qy, pz - qz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@jit
def _segment_crosses_triangle(ax, ay, az, bx, by, bz, tri):
    """True when the segment [a, b] meets the triangle (Moller-Trumbore, t in [0, 1])."""
    e1x, e1y, e1z = tri[1, 0] - tri[0, 0], tri[1, 1] - tri[0, 1], tri[1, 2] - tri[0, 2]
    e2x, e2y, e2z = tri[2, 0] - tri[0, 0], tri[2, 1] - tri[0, 1], tri[2, 2] - tri[0, 2]
    dx, dy, dz = bx - ax, by - ay, bz - az
    hx, hy, hz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
    det = e1x * hx + e1y * hy + e1z * hz
    if abs(det) < 1e-15:
        return False
    inv = 1.0 / det
    sx, sy, sz = ax - tri[0, 0], ay - tri[0, 1], az - tri[0, 2]
    u = inv * (sx * hx + sy * hy + sz * hz)
    if u < 0.0 or u > 1.0:
        return False
    qx, qy, qz = sy * e1z - sz * e1y, sz * e1x - sx * e1z, sx * e1y - sy * e1x
    v = inv * (dx * qx + dy * qy + dz * qz)
    if v < 0.0 or u + v > 1.0:
        return False
    t = inv * (e2x * qx + e2y * qy + e2z * qz)
    return 0.0 <= t <= 1.0


@jit
def _segment_triangle_distance(ax, ay, az, bx, by, bz, tri):
    """Exact distance between the segment [a, b] and a triangle (0 when they meet)."""
    if _segment_crosses_triangle(ax, ay, az, bx, by, bz, tri):
        return 0.0
    best = min(_point_triangle_distance(ax, ay, az, tri), _point_triangle_distance(bx, by, bz, tri))
    for e in range(3):
        f = (e + 1) % 3
        d = _segment_distance(
            ax, ay, az, bx, by, bz,
            tri[e, 0], tri[e, 1], tri[e, 2], tri[f, 0], tri[f, 1], tri[f, 2],
        )  # fmt: skip
        best = min(best, d)
    return best


@jit
def waste_height(heights, grid, x, y):
    """Height of the waste surface under (x, y); 0 (the floor) off the grid."""
    ny, nx = heights.shape
    u = (x - grid[0]) / grid[2]
    v = (y - grid[1]) / grid[2]
    if u < 0.0 or v < 0.0 or u > nx - 1 or v > ny - 1:
        return 0.0
    i = min(int(u), nx - 2)
    j = min(int(v), ny - 2)
    fu = u - i
    fv = v - j
    h00 = heights[j, i]
    h11 = heights[j + 1, i + 1]
    if fu >= fv:
        return h00 + fu * (heights[j, i + 1] - h00) + fv * (h11 - heights[j, i + 1])
    return h00 + fv * (heights[j + 1, i] - h00) + fu * (h11 - heights[j + 1, i])


@jit
def _segment_waste_distance(heights, cell_max, grid, ax, ay, az, bx, by, bz, limit, tri):
    """Signed distance from the segment [a, b] to the waste: exact when below `limit`
    (else infinity: it is at least `limit`); negative (minus the deeper end's depth) when
    an end is under the surface. tri is scratch (3, 3)."""
    gap_a = az - waste_height(heights, grid, ax, ay)
    gap_b = bz - waste_height(heights, grid, bx, by)
    if gap_a < 0.0 or gap_b < 0.0:
        return min(gap_a, gap_b)
    # The surface point under an end is at most its gap away: nothing farther can be nearest.
    limit = min(limit, max(min(gap_a, gap_b), 1e-12) * (1.0 + 1e-12))
    ny, nx = heights.shape
    x0, y0, h = grid[0], grid[1], grid[2]
    low = min(az, bz)
    xmin, xmax = min(ax, bx), max(ax, bx)
    ymin, ymax = min(ay, by), max(ay, by)
    i0 = max(math.floor((xmin - limit - x0) / h), 0)
    i1 = min(math.floor((xmax + limit - x0) / h), nx - 2)
    j0 = max(math.floor((ymin - limit - y0) / h), 0)
    j1 = min(math.floor((ymax + limit - y0) / h), ny - 2)
    highest = -math.inf
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            highest = max(highest, cell_max[j, i])
    if low - highest >= limit:
        return math.inf  # every cell in reach is lower than the limit below the segment
    best = limit
    found = False
    # First the cells under the two ends: usually the nearest, they make the bound tight.
    for e in range(2):
        ex = ax if e == 0 else bx
        ey = ay if e == 0 else by
        i = math.floor((ex - x0) / h)
        j = math.floor((ey - y0) / h)
        if 0 <= i <= nx - 2 and 0 <= j <= ny - 2:
            d = _cell_distance(heights, x0, y0, h, i, j, ax, ay, az, bx, by, bz, tri)
            if d < best:
                best = d
                found = True
    for j in range(j0, j1 + 1):
        cy0 = y0 + j * h
        gap_y = max(cy0 - ymax, ymin - (cy0 + h), 0.0)
        if gap_y >= best:
            continue
        for i in range(i0, i1 + 1):
            gap_z = low - cell_max[j, i]
            if gap_z >= best:
                continue
            cx0 = x0 + i * h
            gap_x = max(cx0 - xmax, xmin - (cx0 + h), 0.0)
            gap_z = max(gap_z, 0.0)
            if gap_x * gap_x + gap_y * gap_y + gap_z * gap_z >= best * best:
                continue
            d = _cell_distance(heights, x0, y0, h, i, j, ax, ay, az, bx, by, bz, tri)
            if d < best:
                best = d
                found = True
    return best if found else math.inf


@jit
def _cell_distance(heights, x0, y0, h, i, j, ax, ay, az, bx, by, bz, tri):
    """Distance from the segment [a, b] to the two triangles of cell (i, j)."""
    cx0 = x0 + i * h
    cy0 = y0 + j * h
    best = math.inf
    for lower in range(2):
        tri[0, 0], tri[0, 1], tri[0, 2] = cx0, cy0, heights[j, i]
        tri[2, 0], tri[2, 1], tri[2, 2] = cx0 + h, cy0 + h, heights[j + 1, i + 1]
        if lower == 1:
            tri[1, 0], tri[1, 1], tri[1, 2] = cx0 + h, cy0, heights[j, i + 1]
        else:
            tri[1, 0], tri[1, 1], tri[1, 2] = cx0, cy0 + h, heights[j + 1, i]
        best = min(best, _segment_triangle_distance(ax, ay, az, bx, by, bz, tri))
    return best


@jit
def world_clearance_kernel(
    points, radii, objects, bounds, heights, cell_max, grid, links, cap, tank_ft, tank_link,
    tank_surface,
):  # fmt: skip
    """Lower tank_ft (N,) where a link of `links` (k0, k1: links k0..k1-1) is nearer an
    object or the waste.

    points (N, 13, 3); surfaces written: FIRST_OBSTACLE + k for object k, FIRST_OBSTACLE + M
    for the waste (an empty heights (0, 0) means no waste). tank_link and tank_surface
    follow the minimum. With a finite `cap` (feet) the result is min(clearance, cap):
    exact below the cap, the cap above it (the trainer and the limiter need no more), so it
    is never more than the true clearance.
    """
    first = 4
    n_objects = objects.shape[0]
    has_waste = heights.shape[0] > 0
    tri = np.empty((3, 3))
    for n in range(points.shape[0]):
        best = tank_ft[n]
        for k in range(links[1] - 1, links[0] - 1, -1):  # from the gripper up
            ax, ay, az = points[n, k, 0], points[n, k, 1], points[n, k, 2]
            bx, by, bz = points[n, k + 1, 0], points[n, k + 1, 1], points[n, k + 1, 2]
            radius = radii[k]
            for m in range(n_objects):
                reach = min(best, cap) + radius
                bound = bounds[m]
                if (
                    min(ax, bx) - reach > bound[7]
                    or max(ax, bx) + reach < bound[4]
                    or min(ay, by) - reach > bound[8]
                    or max(ay, by) + reach < bound[5]
                    or min(az, bz) - reach > bound[9]
                    or max(az, bz) + reach < bound[6]
                ):
                    continue  # the boxes round the link and the object are farther apart
                value = -radius + _segment_object_fast(
                    objects[m], bound, ax, ay, az, bx, by, bz, reach
                )
                if value < best:
                    best = value
                    tank_link[n] = k
                    tank_surface[n] = first + m
            if has_waste:
                limit = max(min(best, cap) + radius, 1e-9)
                if min(az, bz) - grid[3] >= limit:
                    continue  # the link is higher above the waste's top than the limit
                d = _segment_waste_distance(
                    heights, cell_max, grid, ax, ay, az, bx, by, bz, limit, tri
                )
                value = d - radius
                if value < best:
                    best = value
                    tank_link[n] = k
                    tank_surface[n] = first + n_objects
        tank_ft[n] = min(best, cap)


@jit
def world_point_kernel(points, objects, heights, cell_max, grid, limit, out):
    """Signed distance of points (N, 3) to the nearest object or the waste (capped at
    `limit`), for the grid's inside-the-tank test."""
    tri = np.empty((3, 3))
    for n in range(points.shape[0]):
        x, y, z = points[n, 0], points[n, 1], points[n, 2]
        best = limit
        for m in range(objects.shape[0]):
            best = min(best, _object_sdf(objects[m], x, y, z))
        if heights.shape[0] > 0:
            best = min(
                best, _segment_waste_distance(heights, cell_max, grid, x, y, z, x, y, z, best, tri)
            )
        out[n] = best


@jit
def segment_object_kernel(obj, a, b, out):
    """Signed distance from each segment [a[n], b[n]] (N, 3) to one packed object."""
    for n in range(a.shape[0]):
        out[n] = _segment_object_distance(obj, a[n, 0], a[n, 1], a[n, 2], b[n, 0], b[n, 1], b[n, 2])
