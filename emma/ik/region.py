"""The table's reached region (a part of `TableIK`): grid coordinates, whether a point lies
in the reached cells, a point's cell and its spread, seam and edge cells, the nearest point
of the region, and the cells' interpolation.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import N_POSITIONING
from emma.ik import _ik_kernels
from emma.ik._ik_kernels import STATUS_OUTSIDE
from emma.ik._numpy import _interpolate_numpy
from emma.ik.cells import _Cells
from emma.ik.nearest import _kernel_input, _nearest_in_grid
from emma.tables.table import Table
from emma.validate import as_array, as_points


class Region:
    """Where the table reaches, and its cells' interpolation (see `emma.ik.table_ik`)."""

    # What TableIK gives its parts (set in its __init__).
    _model: Model
    _table: Table
    _plane: bool
    _seam_deg: float
    _kernels: bool
    _cells: _Cells
    _cell_args: tuple[Any, ...]
    _hull_cells: _Cells
    _hull_cell_args: tuple[Any, ...]
    _layer: np.ndarray

    @property
    def ndim(self) -> int:
        """Number of grid coordinates: 2 (plane: r, z) or 3 (volume: x, y, z)."""
        return int(self._cells.axes.shape[0])

    def grid_coordinates(self, points: np.ndarray) -> np.ndarray:
        """World points `(..., 3)` -> the table's grid coordinates `(..., ndim)` (ft)."""
        p = as_points(points)
        if self._plane:
            return np.stack([np.hypot(p[..., 0], p[..., 1]), p[..., 2]], axis=-1)
        return p.copy()

    def contains_grid(self, coords: np.ndarray) -> np.ndarray:
        """Per grid coordinate `(..., ndim)` (ft): inside the reached cells, the hull of
        their reached corners (bool `(...)`)."""
        coords = as_array(coords, (self.ndim,), "coords")
        flat = _kernel_input(coords.reshape(-1, self.ndim))
        status = self._interpolate(flat, hull=True)[1]
        return (status != STATUS_OUTSIDE).reshape(coords.shape[:-1])

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Per world point `(..., 3)`: inside the reached cells (bool `(...)`)."""
        return self.contains_grid(self.grid_coordinates(points))

    def cell_index(self, coords: np.ndarray) -> np.ndarray:
        """Flat index `(...)` of the cell holding each grid coordinate `(..., ndim)` (ft);
        points beyond the grid get the nearest cell."""
        coords = as_array(coords, (self.ndim,), "coords")
        cells = self._cells
        index = np.zeros(coords.shape[:-1], dtype=np.int64)
        for a in range(self.ndim):
            length = int(cells.axis_len[a])
            axis = cells.axes[a, :length]
            c = np.clip(np.searchsorted(axis, coords[..., a], side="right") - 1, 0, length - 2)
            index += c * cells.strides[a, 0]
        return index

    def cell_spread(self, coords: np.ndarray) -> np.ndarray:
        """Per grid coordinate `(..., ndim)`: the largest range of one joint (rad) over the
        reached corners of its cell (the mast left out for a plane table). A large spread
        marks a seam of the table, where neighbours take different arm shapes and their
        interpolation is far from any target."""
        return np.asarray(self._cells.spread[self.cell_index(coords)])

    @property
    def cell_spreads(self) -> np.ndarray:
        """`cell_spread` of every cell `(cells,)` (rad), by flat cell index, read-only."""
        return self._cells.spread

    @property
    def seam_deg(self) -> float:
        """Corners further apart than this in one joint lie on different branches (deg)."""
        return self._seam_deg

    @property
    def seam_cells(self) -> np.ndarray:
        """Per cell `(cells,)` by flat cell index: a seam cell (its corners lie on more than
        one branch: `cell_spread` beyond `seam_deg`), read-only."""
        return self._cells.seam

    @property
    def edge_layer(self) -> np.ndarray:
        """Per node `shape`: filled by the edge layer (unreached, given a legal
        configuration near it; see the module docstring), read-only."""
        return self._layer.reshape(self._table.grid.shape)

    @property
    def edge_cells(self) -> np.ndarray:
        """Per cell `(cells,)` by flat cell index: a corner of the cell is the edge layer's
        (its interpolation uses it; a plane table's mast turns off the azimuth there)."""
        return self._cells.pattern != self._cells.reached_pattern

    def in_seam_cell(self, coords: np.ndarray) -> np.ndarray:
        """Per grid coordinate `(..., ndim)` (ft): its cell is a seam cell (bool `(...)`)."""
        return np.asarray(self._cells.seam[self.cell_index(coords)])

    def nearest_grid(self, coords: np.ndarray) -> np.ndarray:
        """Nearest grid coordinates `(..., ndim)` of the reached cells (the point itself when
        inside; `solve` names the nearest point a legal configuration reaches)."""
        coords = as_array(coords, (self.ndim,), "coords")
        flat = _kernel_input(coords.reshape(-1, self.ndim))
        out = flat.copy()
        outside = self._interpolate(flat, hull=True)[1] == STATUS_OUTSIDE
        if outside.any():
            out[outside] = _nearest_in_grid(self._hull_cells, flat[outside])
        return out.reshape(coords.shape)

    def nearest(self, points: np.ndarray) -> np.ndarray:
        """Nearest reachable world point `(..., 3)` to each point (itself when inside)."""
        p = as_points(points)
        return self._world(p, self.nearest_grid(self.grid_coordinates(p)))

    def _world(self, p: np.ndarray, coords: np.ndarray) -> np.ndarray:
        """Grid coordinates back to world points, keeping the azimuth of `p` (plane)."""
        if not self._plane:
            return coords.copy()
        phi = np.arctan2(p[..., 1], p[..., 0])
        r = coords[..., 0]
        return np.stack([r * np.cos(phi), r * np.sin(phi), coords[..., 1]], axis=-1)

    def _interpolate(self, coords: np.ndarray, hull: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Raw q10 `(N, 10)` and status `(N,)` for grid coordinates `(N, ndim)`, in the
        cells with the edge layer (hull: of the reached corners only)."""
        cells, args = (
            (self._hull_cells, self._hull_cell_args) if hull else (self._cells, self._cell_args)
        )
        if not self._kernels:
            return _interpolate_numpy(cells, coords, not self._plane)[:2]
        q10 = np.empty((len(coords), N_POSITIONING))
        status = np.empty(len(coords), dtype=np.int8)
        _ik_kernels.interpolate_kernel(coords, args, not self._plane, q10, status)
        return q10, status

    def _coords(self, p: np.ndarray) -> np.ndarray:
        """Grid coordinates `(N, ndim)` of a flat batch of world points `(N, 3)`."""
        if self._plane:
            return np.stack([np.hypot(p[:, 0], p[:, 1]), p[:, 2]], axis=-1)
        return np.ascontiguousarray(p)
