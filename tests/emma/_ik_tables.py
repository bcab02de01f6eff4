"""Small IK tables for the IK and path tests, built once per test session.

`scipy_table()` solves every node of a coarse plane grid with scipy least squares, each
node warm-started from its already solved neighbour (so neighbours are close), and keeps
the legal solutions within 1 inch. It stands in for a trained table and is independent of
the trainer.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from scipy.optimize import least_squares

from emma import default_model
from emma.grid import plane_grid
from emma.kinematics import tcp_and_jacobian
from emma.table import Reason, Table, model_meta, neighbour_penalty

TOLERANCE_FT = 1.0 / 12.0


@cache
def scipy_table(spacing_ft: float = 2.0) -> Table:
    """A plane table over x 18..34 ft, z 2..26 ft; the low inner corner is not reached."""
    model = default_model()
    grid = plane_grid((18.0, 34.0), (2.0, 26.0), spacing_ft, model=model, name="scipy")
    margin = np.radians(2.0)
    lower = model.independent_lower[1:10] + margin
    upper = model.independent_upper[1:10] - margin

    def q20(q9: np.ndarray) -> np.ndarray:
        return model.expand(np.concatenate([[0.0], q9]))

    def solve(node: np.ndarray, start: np.ndarray, pull: float = 0.02) -> np.ndarray:
        def residual(q9: np.ndarray) -> np.ndarray:
            return np.concatenate([model.tcp(q20(q9)) - node, pull * (q9 - start)])

        def jacobian(q9: np.ndarray) -> np.ndarray:
            return np.vstack([tcp_and_jacobian(model.arm, q20(q9))[1][:, 1:], pull * np.eye(9)])

        x0 = np.clip(start, lower, upper)
        fit = least_squares(residual, x0, jac=jacobian, bounds=(lower, upper), xtol=1e-12)
        return fit.x

    nx, nz = grid.shape
    q10 = np.zeros((nx, nz, 10))
    reached = np.zeros((nx, nz), dtype=bool)
    error = np.full((nx, nz), np.nan)
    seed = np.radians([20.0, 25.0, 25.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for i in range(nx):
        for j in range(nz):
            if i > 0 and reached[i - 1, j]:
                start = q10[i - 1, j, 1:]
            elif j > 0 and reached[i, j - 1]:
                start = q10[i, j - 1, 1:]
            else:
                start = seed
            q9 = solve(grid.nodes[i, j], start)
            q = q20(q9)
            q10[i, j, 1:] = q9
            error[i, j] = np.linalg.norm(model.tcp(q) - grid.nodes[i, j])
            reached[i, j] = error[i, j] <= TOLERANCE_FT and bool(model.is_legal(q))
    q10[~reached] = 0.0
    reason = np.where(reached, Reason.REACHED, Reason.OUT_OF_REACH).astype(np.int8)
    meta = {**model_meta(model), "tolerance_ft": TOLERANCE_FT, "trainer": "scipy fixture"}
    return Table(
        grid=grid,
        q10=q10,
        reached=reached,
        error_ft=error,
        penalty=neighbour_penalty(grid, q10, reached),
        reason=reason,
        meta=meta,
    )
