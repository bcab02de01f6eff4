"""Small IK tables for the IK and path tests, built once per test session.

`trained_table()` is a coarse plane table trained by `emma.training.trainer` (a few seconds).
`with_hole(table, ...)` marks a block of its nodes unreached, so that tests of partial
cells, of the reached region's boundary and of routing do not depend on which nodes the
trainer happens to reach.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from emma import default_model
from emma.tables.grid import plane_grid
from emma.tables.table import Reason, Table, neighbour_penalty
from emma.training.trainer import train

X_RANGE_FT = (22.0, 34.0)
Z_RANGE_FT = (8.0, 26.0)
SPACING_FT = 2.0


@cache
def trained_table() -> Table:
    """A plane table over x 22..34 ft, z 8..26 ft at 2 ft (70 nodes), trained with the
    defaults (about a second)."""
    model = default_model()
    grid = plane_grid(X_RANGE_FT, Z_RANGE_FT, SPACING_FT, model=model, name="coarse test")
    return train(model, grid, seed=0)


def with_hole(table: Table, x_ft: tuple[float, float], z_ft: tuple[float, float]) -> Table:
    """The table with every node in x_ft x z_ft (closed ranges, ft) marked unreached."""
    x, z = table.grid.axes
    X, Z = np.meshgrid(x, z, indexing="ij")
    hole = _between(X, x_ft) & _between(Z, z_ft)
    reached = table.reached & ~hole
    q10 = np.where(reached[..., None], table.q10, 0.0)
    reason = np.where(hole & table.reached, Reason.OUT_OF_REACH, table.reason).astype(np.int8)
    return Table(
        grid=table.grid,
        q10=q10,
        reached=reached,
        error_ft=table.error_ft,
        penalty=neighbour_penalty(table.grid, q10, reached),
        reason=reason,
        meta=table.meta,
    )


HOLE_X_FT = (26.0, 28.0)
HOLE_Z_FT = (14.0, 16.0)


def with_seam(
    table: Table, x_ft: tuple[float, float], z_ft: tuple[float, float], turn_deg: float
) -> Table:
    """The table with the wrist pitch of the nodes in x_ft x z_ft turned by turn_deg: their
    cells with the other nodes then interpolate between far-apart shapes, like a seam."""
    x, z = table.grid.axes
    X, Z = np.meshgrid(x, z, indexing="ij")
    band = _between(X, x_ft) & _between(Z, z_ft) & table.reached
    q10 = table.q10.copy()
    q10[band, 9] += np.radians(turn_deg)
    return Table(
        grid=table.grid,
        q10=q10,
        reached=table.reached,
        error_ft=table.error_ft,
        penalty=neighbour_penalty(table.grid, q10, table.reached),
        reason=table.reason,
        meta=table.meta,
    )


def _between(values: np.ndarray, bounds: tuple[float, float]) -> np.ndarray:
    """values within the closed range `bounds`."""
    return np.asarray((values >= bounds[0]) & (values <= bounds[1]))


@cache
def holed_table() -> Table:
    """The trained table without its 4 nodes x 26..28 ft, z 14..16 ft: targets in
    x 24..30, z 12..18 ft are out of the reached cells, but for the cells' corner triangles."""
    return with_hole(trained_table(), HOLE_X_FT, HOLE_Z_FT)
