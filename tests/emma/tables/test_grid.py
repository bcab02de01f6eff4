"""Grids: default shapes, neighbours, checkerboard colours, inside masks."""

from __future__ import annotations

import numpy as np
import pytest

from emma import ConfigurationError, ShapeError, default_model
from emma.tables.grid import (
    Grid,
    default_dome_grid,
    default_plane_grid,
    inside_tank,
    plane_grid,
    volume_grid,
)


def test_default_plane_grid_is_22_by_29_nodes_one_foot_apart() -> None:
    grid = default_plane_grid()
    assert grid.kind == "plane"
    assert grid.shape == (22, 29)
    assert grid.size == 638 == grid.n_inside
    assert grid.axes[0][0] == 15.0 and grid.axes[0][-1] == 36.0
    assert grid.axes[1][0] == 1.0 and grid.axes[1][-1] == 29.0
    assert grid.spacing_ft == (1.0, 1.0)
    np.testing.assert_array_equal(grid.nodes[3, 4], [18.0, 0.0, 5.0])


def test_plane_grid_has_four_neighbours_inside_and_pairs_are_unique() -> None:
    grid = default_plane_grid()
    nx, nz = grid.shape
    assert len(grid.neighbour_pairs) == (nx - 1) * nz + nx * (nz - 1)
    assert (grid.neighbour_pairs[:, 0] < grid.neighbour_pairs[:, 1]).all()
    assert len(np.unique(grid.neighbour_pairs, axis=0)) == len(grid.neighbour_pairs)
    count = (grid.neighbour_table >= 0).sum(axis=1).reshape(grid.shape)
    assert count[5, 5] == 4 and count[0, 0] == 2 and count[0, 5] == 3


def test_neighbours_are_one_spacing_apart_and_have_other_colour() -> None:
    for grid in (default_plane_grid(), volume_grid((0, 3), (-2, 2), (1, 4), 1.0)):
        a, b = grid.neighbour_pairs.T
        flat = grid.nodes.reshape(-1, 3)
        np.testing.assert_allclose(np.linalg.norm(flat[a] - flat[b], axis=1), 1.0)
        colour = grid.colour.reshape(-1)
        assert (colour[a] != colour[b]).all()


def test_volume_grid_interior_node_has_six_neighbours() -> None:
    grid = volume_grid((0, 2), (0, 2), (0, 2), 1.0)
    centre = np.ravel_multi_index((1, 1, 1), grid.shape)
    assert sorted(grid.neighbour_table[centre]) == sorted(
        np.ravel_multi_index(i, grid.shape)
        for i in [(0, 1, 1), (2, 1, 1), (1, 0, 1), (1, 2, 1), (1, 1, 0), (1, 1, 2)]
    )


def test_neighbour_table_columns_follow_axes_even_with_one_node_axes() -> None:
    grid = plane_grid((15, 17), (1, 1), 1.0)
    assert grid.shape == (3, 1)
    np.testing.assert_array_equal(
        grid.neighbour_table, [[-1, 1, -1, -1], [0, 2, -1, -1], [1, -1, -1, -1]]
    )


def test_outside_nodes_have_no_neighbours() -> None:
    grid = default_plane_grid()
    inside = grid.inside.copy()
    inside[4, 4] = False
    holed = grid.with_inside(inside)
    centre = np.ravel_multi_index((4, 4), grid.shape)
    assert (holed.neighbour_table[centre] == -1).all()
    assert centre not in holed.neighbour_pairs


def test_dome_grid_keeps_only_nodes_under_the_dome_with_clearance() -> None:
    model = default_model()
    grid = default_dome_grid(model)
    assert grid.axes[1][0] == 30.0 and grid.axes[1][-1] == 38.0
    assert 0 < grid.n_inside < grid.size
    inside_nodes = grid.nodes[grid.inside]
    assert inside_tank(model, inside_nodes).all()
    # The apex is at 39 ft: at z = 38 ft only nodes near the axis are under the dome.
    top = grid.inside[:, -1]
    assert top[:5].all() and not top[-10:].any()


def test_fractional_index_is_linear_and_extrapolates() -> None:
    grid = default_plane_grid()
    np.testing.assert_allclose(
        grid.fractional_index(np.array([[15.0, 1.0], [20.5, 3.25], [14.0, 30.0]])),
        [[0.0, 0.0], [5.5, 2.25], [-1.0, 29.0]],
    )
    np.testing.assert_allclose(grid.frame_coordinates(np.array([3.0, 4.0, 7.0])), [5.0, 7.0])


def test_grid_arrays_are_read_only() -> None:
    grid = default_plane_grid()
    for array in (grid.nodes, grid.inside, grid.colour, grid.neighbour_pairs, grid.axes[0]):
        with pytest.raises(ValueError):
            array[...] = 0


def test_bad_grids_are_refused_with_the_allowed_range() -> None:
    with pytest.raises(ConfigurationError, match="positive"):
        plane_grid((15, 36), (1, 29), 0.0)
    with pytest.raises(ConfigurationError, match="start <= stop"):
        plane_grid((36, 15), (1, 29), 1.0)
    with pytest.raises(ConfigurationError, match="at most"):
        volume_grid((0, 100), (0, 100), (0, 100), 0.1)
    with pytest.raises(ConfigurationError, match="increasing"):
        Grid("plane", (np.array([1.0, 0.0]), np.array([0.0])), np.ones((2, 1), bool))
    with pytest.raises(ShapeError):
        Grid("plane", (np.array([0.0, 1.0]), np.array([0.0])), np.ones((3, 1), bool))
