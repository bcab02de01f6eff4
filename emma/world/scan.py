"""A waste surface from a scan: a mesh or a point cloud resampled on a floor grid."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from emma.arm.tank import TankConfig, WasteSurface
from emma.errors import ConfigurationError, WorldFileError


def floor_grid(spacing_ft: float, radius_ft: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Node coordinates (x (nx,), y (ny,)) of a height map covering the tank's floor."""
    radius = TankConfig().radius_ft if radius_ft is None else radius_ft
    n = math.ceil(radius / spacing_ft)
    axis = np.arange(-n, n + 1) * spacing_ft
    return axis, axis.copy()


def waste_from_scan(path: Path, *, spacing_ft: float = 1.0, scale: float = 1.0) -> WasteSurface:
    """The waste surface from a scanned mesh or point cloud (STL, PLY, OBJ; world frame,
    `scale` feet per file unit), resampled on a grid covering the tank's floor: the highest
    surface point above each node; nodes the scan does not cover take their nearest
    covered node's height."""
    import trimesh

    if not path.is_file():
        raise WorldFileError(f"{path}: no such file")
    try:
        loaded: Any = trimesh.load(str(path), force=None)
    except Exception as error:  # trimesh raises many kinds for a damaged file
        raise WorldFileError(f"{path}: not a readable mesh or point cloud: {error}") from None
    if isinstance(loaded, trimesh.Scene):
        loaded = (
            loaded.to_geometry()
            if hasattr(loaded, "to_geometry")
            else loaded.dump(concatenate=True)
        )
    xs, ys = floor_grid(spacing_ft)
    heights = np.full((len(ys), len(xs)), -np.inf)
    if isinstance(loaded, trimesh.Trimesh) and len(loaded.faces):
        _rasterise(np.asarray(loaded.triangles, dtype=float) * scale, xs, ys, heights)
    elif hasattr(loaded, "vertices") and len(loaded.vertices):
        _bin_points(np.asarray(loaded.vertices, dtype=float) * scale, xs, ys, heights)
    else:
        raise WorldFileError(f"{path}: holds no triangles and no points")
    covered = np.isfinite(heights)
    if not covered.any():
        raise WorldFileError(f"{path}: no part of the scan lies over the tank's floor")
    if not covered.all():
        from scipy import ndimage

        _, index = ndimage.distance_transform_edt(~covered, return_indices=True)
        heights = heights[index[0], index[1]]
    heights = np.clip(heights, 0.0, None)
    try:
        return WasteSurface((float(xs[0]), float(ys[0])), spacing_ft, heights, source=path.name)
    except ConfigurationError as error:
        raise WorldFileError(f"{path}: {error}") from None


def _rasterise(triangles: np.ndarray, xs: np.ndarray, ys: np.ndarray, heights: np.ndarray) -> None:
    """heights[j, i] <- the highest triangle above node (xs[i], ys[j])."""
    h = float(xs[1] - xs[0])
    x0, y0 = float(xs[0]), float(ys[0])
    for tri in triangles:
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = tri
        det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
        if abs(det) < 1e-12:
            continue  # a vertical or degenerate triangle covers no node from above
        i0 = max(math.ceil((min(ax, bx, cx) - x0) / h), 0)
        i1 = min(math.floor((max(ax, bx, cx) - x0) / h), len(xs) - 1)
        j0 = max(math.ceil((min(ay, by, cy) - y0) / h), 0)
        j1 = min(math.floor((max(ay, by, cy) - y0) / h), len(ys) - 1)
        if i0 > i1 or j0 > j1:
            continue
        X, Y = np.meshgrid(xs[i0 : i1 + 1], ys[j0 : j1 + 1])
        l1 = ((by - cy) * (X - cx) + (cx - bx) * (Y - cy)) / det
        l2 = ((cy - ay) * (X - cx) + (ax - cx) * (Y - cy)) / det
        l3 = 1.0 - l1 - l2
        inside = (l1 >= -1e-9) & (l2 >= -1e-9) & (l3 >= -1e-9)
        z = np.where(inside, l1 * az + l2 * bz + l3 * cz, -np.inf)
        block = heights[j0 : j1 + 1, i0 : i1 + 1]
        np.maximum(block, z, out=block)


def _bin_points(points: np.ndarray, xs: np.ndarray, ys: np.ndarray, heights: np.ndarray) -> None:
    """heights[j, i] <- the highest point nearest node (xs[i], ys[j])."""
    h = float(xs[1] - xs[0])
    i = np.rint((points[:, 0] - xs[0]) / h).astype(np.intp)
    j = np.rint((points[:, 1] - ys[0]) / h).astype(np.intp)
    keep = (i >= 0) & (i < len(xs)) & (j >= 0) & (j < len(ys))
    np.maximum.at(heights, (j[keep], i[keep]), points[keep, 2])
