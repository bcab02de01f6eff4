"""Table IK: interpolation, refinement, the reached region and its answers."""

from __future__ import annotations

import numpy as np
import pytest
from _ik_tables import holed_table, trained_table, with_seam

from emma import NonFiniteError, ShapeError, TableIK, default_model
from emma.arm import _kernels as core_kernels
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT
from emma.ik.table_ik import OUT_OF_WORKSPACE, REASONS, SEAM_CELL
from emma.tables.grid import Grid
from emma.tables.table import Reason, Table, model_meta, neighbour_penalty

MODEL = default_model()
INCH = 1.0 / 12.0


@pytest.fixture(scope="module")
def table() -> Table:
    """A trained coarse table with a hole of unreached nodes in its middle."""
    return holed_table()


@pytest.fixture(scope="module")
def ik(table: Table) -> TableIK:
    return TableIK(MODEL, table)


@pytest.fixture(scope="module")
def hull_ik(table: Table) -> TableIK:
    """The holed table's IK without the continuation beyond its reached cells (the hole's
    nodes are reachable: tests/emma/ik/test_ik_edge.py answers them)."""
    return TableIK(MODEL, table, extrapolate=False)


@pytest.fixture(scope="module")
def full_ik() -> TableIK:
    return TableIK(MODEL, trained_table())


def cylindrical(r: np.ndarray, z: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """World points `(..., 3)` from cylindrical coordinates (ft, rad)."""
    return np.stack(np.broadcast_arrays(r * np.cos(phi), r * np.sin(phi), z), axis=-1)


def random_targets(ik: TableIK, n: int, seed: int = 0) -> np.ndarray:
    """`n` random world targets inside the table's reached cells."""
    rng = np.random.default_rng(seed)
    axes = ik.table.grid.axes
    r = rng.uniform(axes[0][0], axes[0][-1], 4 * n)
    z = rng.uniform(axes[1][0], axes[1][-1], 4 * n)
    p = cylindrical(r, z, rng.uniform(-np.pi, np.pi, 4 * n))
    return p[ik.contains(p)][:n]


def largest_joint_step(q: np.ndarray) -> float:
    """Largest change of any joint between consecutive configurations `(M, 20)` (rad)."""
    return float(np.abs(np.diff(q, axis=0)).max())


# ------------------------------------------------------------------ nodes and accuracy


def test_raw_ik_returns_the_node_configuration_at_every_reached_node(
    ik: TableIK, full_ik: TableIK
) -> None:
    for solver in (ik, full_ik):
        table = solver.table
        result = solver.solve(table.nodes[table.reached], refine=False)
        np.testing.assert_array_equal(result.q, table.q[table.reached])
        assert result.ok.all()


def test_raw_ik_at_rotated_nodes_turns_only_the_mast(ik: TableIK, table: Table) -> None:
    phi = np.linspace(-3.0, 3.0, int(table.reached.sum()))
    nodes = table.nodes[table.reached]
    result = ik.solve(cylindrical(nodes[:, 0], nodes[:, 2], phi), refine=False)
    expected = table.q[table.reached].copy()
    expected[:, 0] = phi
    np.testing.assert_allclose(result.q, expected, atol=1e-12)


def test_refined_error_is_far_below_a_thousandth_of_an_inch(ik: TableIK) -> None:
    targets = random_targets(ik, 3000)
    result = ik.solve(targets)
    assert result.ok.all()
    assert float(result.error_ft.max()) < 0.001 * INCH
    np.testing.assert_allclose(MODEL.tcp(result.q), targets, atol=0.001 * INCH)


def test_refinement_can_be_switched_off_and_keeps_the_raw_answer(ik: TableIK) -> None:
    targets = random_targets(ik, 200, seed=1)
    refined = ik.solve(targets)
    raw = ik.solve(targets, refine=False)
    np.testing.assert_array_equal(refined.raw_q, raw.q)
    np.testing.assert_array_equal(raw.raw_q, raw.q)
    assert not raw.refined and refined.refined
    assert float(np.median(raw.error_ft)) > 100 * float(np.median(refined.error_ft))


def test_bare_interpolation_is_the_raw_answer_and_nan_outside(
    ik: TableIK, hull_ik: TableIK
) -> None:
    targets = np.concatenate([random_targets(ik, 50, seed=5), [[27.0, 0.0, 15.0]]])
    q = ik.interpolate(targets)
    np.testing.assert_allclose(q[:-1], ik.solve(targets[:-1], refine=False).q, atol=1e-15)
    # The hole's middle: interpolated from the edge layer's corners (when there is one:
    # numba runs), not without them.
    assert np.isfinite(q[-1]).all() == bool(ik.edge_layer.any())
    assert np.isnan(hull_ik.interpolate(targets[-1])).all()
    assert np.isnan(ik.interpolate(np.array([0.0, 0.0, 15.0]))).all()  # beyond the grid


def test_answers_keep_the_coupling_the_limits_and_the_mast_azimuth(ik: TableIK) -> None:
    targets = random_targets(ik, 500, seed=2)
    result = ik.solve(targets)
    MODEL.reduce(result.q)  # raises CouplingError if a coupling were broken
    assert MODEL.within_limits(result.q).all()
    assert MODEL.is_legal(result.q).all()
    # The mast is the azimuth, but in a cell with a corner of the edge layer, whose
    # configurations turn it off the plane (by as much as they do, at most).
    azimuth = np.arctan2(targets[:, 1], targets[:, 0])
    edge = ik.edge_cells[ik.cell_index(ik.grid_coordinates(targets))]
    assert (~edge).sum() > 400
    np.testing.assert_allclose(result.q[~edge, 0], azimuth[~edge])
    turn = np.abs(np.remainder(result.q[edge, 0] - azimuth[edge] + np.pi, 2 * np.pi) - np.pi)
    layer_turn = np.abs(ik.interpolate(ik.table.nodes[ik.edge_layer])[:, 0])
    assert (turn <= layer_turn.max(initial=0.0) + 1e-12).all()


def test_scalar_and_batch_queries_agree(ik: TableIK) -> None:
    targets = random_targets(ik, 20, seed=3)
    batch = ik.solve(targets)
    for k, target in enumerate(targets):
        single = ik.solve(target)
        assert single.q.shape == (20,) and single.error_ft.shape == ()
        np.testing.assert_array_equal(single.q, batch.q[k])
        assert bool(single.ok) and str(single.reason) == ""
    nested = ik.solve(targets.reshape(4, 5, 3))
    assert nested.q.shape == (4, 5, 20) and nested.ok.shape == (4, 5)


@pytest.mark.skipif(not core_kernels.AVAILABLE, reason="numba is off")
def test_numba_kernels_and_numpy_agree(table: Table) -> None:
    rng = np.random.default_rng(4)
    r = rng.uniform(10.0, 40.0, 3000)
    z = rng.uniform(-2.0, 30.0, 3000)
    targets = cylindrical(r, z, rng.uniform(-np.pi, np.pi, 3000))
    # The continuation beyond the reached cells is compared in test_ik_edge.py: its search
    # for an unreachable target's nearest point is not bit-stable (many configurations
    # reach the same point).
    fast = TableIK(MODEL, table, use_kernels=True, extrapolate=False)
    slow = TableIK(MODEL, table, use_kernels=False, extrapolate=False)
    for refine in (False, True):
        a, b = fast.solve(targets, refine), slow.solve(targets, refine)
        np.testing.assert_array_equal(a.reason, b.reason)
        np.testing.assert_array_equal(a.partial, b.partial)
        np.testing.assert_allclose(a.q, b.q, atol=1e-12)
        np.testing.assert_allclose(a.nearest_ft, b.nearest_ft, atol=1e-12)
        np.testing.assert_allclose(a.error_ft, b.error_ft, atol=1e-12)


# ------------------------------------------------------------------ continuity


def test_joint_steps_shrink_with_the_step_along_straight_and_circular_paths(
    ik: TableIK,
) -> None:
    # Both paths cross many cell edges; a jump would not shrink with the step.
    t_coarse = np.linspace(0.0, 1.0, 201)
    t_fine = np.linspace(0.0, 1.0, 2001)
    paths = [
        lambda t: cylindrical(30.5 + 3.0 * t, 8.5 + 17.0 * t, 0.3 + 0.0 * t),
        # Round the hole of unreached nodes, three times.
        lambda t: cylindrical(
            28.0 + 4.5 * np.cos(6 * np.pi * t), 15.0 + 6.0 * np.sin(6 * np.pi * t), 2 * t
        ),
    ]
    for path in paths:
        for refine in (False, True):
            coarse = ik.solve(path(t_coarse), refine)
            fine = ik.solve(path(t_fine), refine)
            assert (fine.reason != OUT_OF_WORKSPACE).all()
            assert fine.ok.all() or not refine
            ratio = largest_joint_step(coarse.q) / largest_joint_step(fine.q)
            assert ratio > 7.0, ratio


def test_a_closed_tcp_loop_returns_exactly_the_starting_configuration(ik: TableIK) -> None:
    t = np.linspace(0.0, 2 * np.pi, 4001)
    t[-1] = t[0]
    loop = cylindrical(28.0 + 4.5 * np.cos(t), 15.0 + 6.0 * np.sin(t), 0.5 * np.sin(t))
    for _ in range(3):
        result = ik.solve(loop)
        assert result.ok.all()
        np.testing.assert_array_equal(result.q[-1], result.q[0])


# ------------------------------------------------------------------ the reached region


def test_out_of_workspace_targets_get_the_nearest_reachable_point(
    hull_ik: TableIK, table: Table
) -> None:
    ik = hull_ik
    targets = np.array(
        [
            [27.0, 0.0, 15.0],  # the middle of the hole
            [0.0, -50.0, 14.0],  # beyond the grid, at another azimuth
            [30.0, 0.0, 40.0],  # above the grid
        ]
    )
    result = ik.solve(targets)
    assert not result.ok.any()
    assert list(result.reason) == [OUT_OF_WORKSPACE] * 3
    assert ik.contains(result.nearest_ft).all()
    # No reached node is nearer than the nearest reachable point.
    nodes = table.nodes[table.reached]
    for target, nearest in zip(targets, result.nearest_ft, strict=True):
        r, z = np.hypot(target[0], target[1]), target[2]
        node_distance = np.hypot(nodes[:, 0] - r, nodes[:, 2] - z).min()
        assert np.linalg.norm(nearest - target) <= node_distance + 1e-9
    np.testing.assert_allclose(MODEL.tcp(result.q), result.nearest_ft, atol=0.001 * INCH)
    np.testing.assert_allclose(
        result.error_ft, np.linalg.norm(result.nearest_ft - targets, axis=-1), atol=1e-6
    )
    assert set(np.unique(result.reason)) <= set(REASONS)


def _three_corner_cell(table: Table) -> tuple[int, int, int]:
    """A cell (i, j) with exactly three reached corners, and the missing corner's index."""
    reached = table.reached
    for i in range(reached.shape[0] - 1):
        for j in range(reached.shape[1] - 1):
            corners = [reached[i, j], reached[i + 1, j], reached[i, j + 1], reached[i + 1, j + 1]]
            if sum(corners) == 3:
                return i, j, corners.index(False)
    raise AssertionError("the fixture table has no partial cell")


def test_a_partial_cell_uses_its_reached_corners_and_says_so(
    hull_ik: TableIK, table: Table
) -> None:
    ik = hull_ik
    i, j, missing = _three_corner_cell(table)
    x, z = table.grid.axes
    corner = np.array([(missing >> 0) & 1, (missing >> 1) & 1], dtype=float)
    near_missing = corner * 0.9 + (1 - corner) * 0.1  # in the half of the missing corner
    far_from_missing = corner * 0.1 + (1 - corner) * 0.9
    to_world = lambda u: np.array(  # noqa: E731
        [x[i] + u[0] * (x[i + 1] - x[i]), 0.0, z[j] + u[1] * (z[j + 1] - z[j])]
    )
    inside = ik.solve(to_world(far_from_missing))
    assert bool(inside.partial) and bool(inside.ok)
    outside = ik.solve(to_world(near_missing))
    assert str(outside.reason) == OUT_OF_WORKSPACE and not bool(outside.ok)


def test_bad_input_raises_named_errors(ik: TableIK) -> None:
    with pytest.raises(NonFiniteError):
        ik.solve(np.array([25.0, np.nan, 10.0]))
    with pytest.raises(NonFiniteError):
        ik.solve(np.array([[25.0, 0.0, 10.0], [np.inf, 0.0, 1.0]]))
    with pytest.raises(ShapeError):
        ik.solve(np.zeros((4, 2)))
    with pytest.raises(ShapeError):
        ik.solve("not points")
    with pytest.raises(ShapeError):
        ik.solve(np.zeros((2, 3)), offset_q10=np.zeros((3, 10)))


# ------------------------------------------------------------------ volume tables


@pytest.fixture(scope="module")
def volume_table(full_ik: TableIK) -> Table:
    """A small volume table whose nodes are solved by the plane table's IK."""
    axes = (np.arange(24.0, 31.0, 2.0), np.arange(-2.0, 3.0, 2.0), np.arange(10.0, 17.0, 2.0))
    grid = Grid("volume", axes, np.ones((4, 3, 4), dtype=bool), "volume test")
    result = full_ik.solve(grid.nodes)
    reached = result.ok.copy()
    reached[0, 0, 0] = False  # one unreached corner makes a partial cell
    q10 = np.where(reached[..., None], MODEL.reduce(result.q)[..., :10], 0.0)
    return Table(
        grid=grid,
        q10=q10,
        reached=reached,
        error_ft=result.error_ft,
        penalty=neighbour_penalty(grid, q10, reached),
        reason=np.where(reached, Reason.REACHED, Reason.OUT_OF_REACH).astype(np.int8),
        meta={**model_meta(MODEL), "tolerance_ft": INCH},
    )


def test_volume_tables_interpolate_trilinearly(volume_table: Table) -> None:
    ik = TableIK(MODEL, volume_table, extrapolate=False)
    reached = volume_table.reached
    raw = ik.solve(volume_table.nodes[reached], refine=False)
    np.testing.assert_allclose(raw.q, volume_table.q[reached], atol=1e-12)
    centre = np.array([27.0, 1.0, 13.0])  # the centre of a full cell: the corner mean
    cell = volume_table.q[1:3, 1:3, 1:3].reshape(8, 20)
    np.testing.assert_allclose(ik.solve(centre, refine=False).q, cell.mean(axis=0), atol=1e-12)
    refined = ik.solve(np.array([[27.3, 0.4, 12.2], [25.0, -1.0, 11.0]]))
    assert refined.ok.all() and float(refined.error_ft.max()) < 0.001 * INCH
    assert list(refined.partial) == [False, True]
    far = ik.solve(np.array([24.0, -2.0, 10.0]))  # the unreached corner itself
    assert str(far.reason) == OUT_OF_WORKSPACE
    assert ik.contains(far.nearest_ft)


# ------------------------------------------------------------------ seam cells

SEAM_X_FT = (26.0, 28.0)
SEAM_Z_FT = (8.0, 18.0)


@pytest.fixture(scope="module")
def seamed() -> TableIK:
    """The trained table with a 40-degree seam: the cells x 24..26 and 28..30 ft, z 8..18
    ft have corners on two branches (wrist pitch 40 deg apart)."""
    return TableIK(MODEL, with_seam(trained_table(), SEAM_X_FT, SEAM_Z_FT, 40.0))


def _positioning(q20: np.ndarray) -> np.ndarray:
    """The 9 positioning joints after the mast, from a 20-vector (rad)."""
    return q20[list(FIRST_JOINT_OF_INDEPENDENT[1:10])]


def _node_q9(ik: TableIK, x_ft: float, z_ft: float) -> np.ndarray:
    x, z = ik.table.grid.axes
    return ik.table.q10[int(np.argmin(abs(x - x_ft))), int(np.argmin(abs(z - z_ft))), 1:]


def test_a_seam_cell_interpolates_only_the_branch_of_its_heaviest_corner(
    seamed: TableIK,
) -> None:
    # Cell x 24..26, z 10..12: the x = 26 corners were turned, the x = 24 ones not.
    for x_ft, branch_x_ft in ((25.8, 26.0), (24.2, 24.0)):
        result = seamed.solve(np.array([x_ft, 0.0, 11.0]), refine=False)
        assert bool(result.seam) and bool(result.partial)
        assert str(result.cell_note) == SEAM_CELL
        # Half way up the cell: the mean of the branch's two corners, not of all four.
        expected = 0.5 * (_node_q9(seamed, branch_x_ft, 10.0) + _node_q9(seamed, branch_x_ft, 12.0))
        np.testing.assert_allclose(_positioning(result.raw_q), expected, atol=1e-12)
    plain = seamed.solve(np.array([32.5, 0.0, 11.0]))
    assert not bool(plain.seam) and str(plain.cell_note) == ""


def test_refined_answers_in_seam_cells_are_exact_and_legal(seamed: TableIK) -> None:
    rng = np.random.default_rng(7)
    r = rng.uniform(24.0, 26.0, 300)
    z = rng.uniform(8.0, 18.0, 300)
    targets = cylindrical(r, z, rng.uniform(-np.pi, np.pi, 300))
    result = seamed.solve(targets)
    assert result.seam.all()
    assert result.ok.all(), set(result.reason[~result.ok])
    assert float(result.error_ft.max()) < 1e-3 * INCH
    assert MODEL.is_legal(result.q).all()


def test_a_path_inside_one_branch_of_a_seam_cell_is_continuous(seamed: TableIK) -> None:
    # Along z at x = 25.8 ft the heaviest corner stays on the x = 26 branch.
    for n in (201, 2001):
        path = cylindrical(np.full(n, 25.8), np.linspace(8.2, 17.8, n), np.zeros(n))
        steps = [largest_joint_step(seamed.solve(path, refine).q) for refine in (False, True)]
        if n == 201:
            coarse = steps
    assert all(fine < 0.2 * c for fine, c in zip(steps, coarse, strict=True))


@pytest.mark.skipif(not core_kernels.AVAILABLE, reason="numba is off")
def test_numba_kernels_and_numpy_agree_in_seam_cells() -> None:
    table = with_seam(trained_table(), SEAM_X_FT, SEAM_Z_FT, 40.0)
    rng = np.random.default_rng(5)
    targets = cylindrical(
        rng.uniform(22.0, 34.0, 2000), rng.uniform(8.0, 26.0, 2000), rng.uniform(-3, 3, 2000)
    )
    # The continuation beyond the reached cells is compared in test_ik_edge.py: its search
    # for an unreachable target's nearest point is not bit-stable (many configurations
    # reach the same point).
    fast = TableIK(MODEL, table, use_kernels=True, extrapolate=False)
    slow = TableIK(MODEL, table, use_kernels=False, extrapolate=False)
    for refine in (False, True):
        a, b = fast.solve(targets, refine), slow.solve(targets, refine)
        assert a.seam.any()
        np.testing.assert_array_equal(a.reason, b.reason)
        np.testing.assert_array_equal(a.status, b.status)
        np.testing.assert_allclose(a.q, b.q, atol=1e-10)
