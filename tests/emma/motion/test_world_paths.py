"""Paths in a tank with contents: round a pipe that stands in the way, clear at every
sample; tables and grids that know the contents."""

from __future__ import annotations

import numpy as np
import pytest

from emma.arm.clearance import contents_distance, tank_clearances
from emma.arm.model import Model
from emma.arm.tank import Cylinder, TankConfig
from emma.ik.table_ik import TableIK
from emma.motion.paths import plan_path
from emma.tables.grid import tank_margin_ft, volume_grid
from emma.tables.table import Table
from emma.training.trainer import train

PIPE = Cylinder("pipe", (23.0, 0.0, 4.0), (23.0, 0.0, 24.0), 0.15)
"""A thin vertical pipe in the way of a straight move from x 21 to x 27 at y 0, z 13. It
stands between grid nodes (2 ft apart, none within the TCP's margin of it), so only the
planner's own check of the contents keeps the path off it."""


@pytest.fixture(scope="module")
def pipe_world() -> tuple[Model, Table]:
    model = Model(tank=TankConfig(obstacles=(PIPE,)))
    grid = volume_grid((20.0, 28.0), (-4.0, 4.0), (11.0, 15.0), 2.0, model=model, name="pipe")
    return model, train(model, grid, seed=0)


def test_no_table_node_is_illegal_for_its_world(pipe_world: tuple[Model, Table]) -> None:
    model, table = pipe_world
    assert table.meta["world_hash"] == model.tank.contents_hash
    q = table.q[table.reached]
    assert len(q) > 0.8 * table.grid.n_inside
    assert model.is_legal(q).all()
    # The nodes inside the pipe's keep-out zone are not targets at all.
    nodes = table.grid.nodes[table.grid.inside]
    assert (contents_distance(model.tank, nodes) >= tank_margin_ft(model)).all()


def test_a_path_that_would_cross_a_pipe_goes_round_it(pipe_world: tuple[Model, Table]) -> None:
    model, table = pipe_world
    ik = TableIK(model, table)
    start = ik.solve(np.array([21.0, 0.0, 13.0]))
    assert bool(start.ok)
    path = plan_path(ik, start.q, np.array([27.0, 0.0, 13.0]))
    assert path.routed and path.reaches_target
    # The TCP keeps its margin from the pipe all along the path (a dense check) ...
    s = np.linspace(0.0, path.length_ft, 2000)
    tcp_margin = contents_distance(model.tank, path.point_at(s)).min()
    assert tcp_margin >= tank_margin_ft(model) - 1e-9
    # ... and every waypoint's whole arm its legal clearance from the tank and the pipe.
    arm = model.arm
    assert path.min_tank_clearance_ft >= arm.tank_clearance_ft
    clearances = tank_clearances(model, model.chain_points(path.waypoints_q))
    assert clearances.min() == pytest.approx(path.min_tank_clearance_ft)
    # Going round costs some length, but it is a detour, not a wander.
    assert 6.0 < path.length_ft < 6.0 * 1.6


def test_without_the_pipe_the_same_move_is_straight() -> None:
    model = Model()
    grid = volume_grid((20.0, 28.0), (-2.0, 2.0), (11.0, 15.0), 2.0, model=model, name="free")
    ik = TableIK(model, train(model, grid, seed=0))
    start = ik.solve(np.array([21.0, 0.0, 13.0]))
    path = plan_path(ik, start.q, np.array([27.0, 0.0, 13.0]))
    assert not path.routed and path.length_ft == pytest.approx(6.0, abs=1e-6)


def test_moving_the_pipe_invalidates_the_nodes_next_to_it(pipe_world: tuple[Model, Table]) -> None:
    from emma.world.impact import table_impact

    model, table = pipe_world
    assert table_impact(table, model).invalidated == 0
    moved = Model(tank=TankConfig(obstacles=(PIPE.moved((2.0, 0.0, 0.0)),)))
    impact = table_impact(table, moved)
    assert 0 < impact.invalidated < impact.reached
    nodes = table.grid.nodes.reshape(-1, 3)[impact.nodes]
    # Every invalidated node is near the pipe's new place (x 25), none near its old one only.
    assert (np.hypot(nodes[:, 0] - 25.0, nodes[:, 1]) < 6.0).all()
    assert not moved.is_legal(table.q.reshape(-1, 20)[impact.nodes]).all()
    gone = Model()
    assert table_impact(table, gone).invalidated == 0  # nothing in the way: all still legal


def test_incremental_retraining_after_moving_a_pipe_is_as_good_as_a_full_retrain() -> None:
    from emma.tables.table import Reason
    from emma.training.trainer import retrain_for_world

    pipe = Cylinder("pipe", (24.0, 0.0, 4.0), (24.0, 0.0, 24.0), 0.5)
    old_model = Model(tank=TankConfig(obstacles=(pipe,)))
    new_model = Model(tank=TankConfig(obstacles=(pipe.moved((0.0, 2.0, 0.0)),)))

    def grid_for(model: Model):  # type: ignore[no-untyped-def]
        return volume_grid((18.0, 30.0), (-6.0, 6.0), (9.0, 17.0), 2.0, model=model, name="p")

    old = train(old_model, grid_for(old_model), seed=0)
    full = train(new_model, grid_for(new_model), seed=0)
    table, report = retrain_for_world(old_model, new_model, old, seed=0)
    assert np.array_equal(table.grid.inside, full.grid.inside)
    assert report.invalidated > 0 and report.freed > 0 and report.kept > 0
    assert report.retrained < table.grid.n_inside  # only a part of the table
    # As good as the full retrain: nodes reached, TCP error, neighbour steps.
    ours, theirs = table.stats(), full.stats()
    assert ours["n_reached"] >= theirs["n_reached"] - 0.01 * theirs["n_inside"]
    assert ours["tcp_error_max_in"] <= 1.0
    assert ours["neighbour_step_mean_deg"] <= 1.25 * theirs["neighbour_step_mean_deg"] + 0.5
    assert ours["neighbour_step_max_deg"] <= theirs["neighbour_step_max_deg"] + 10.0
    # Every reached node is legal in the new world; the kept ones are the old answers.
    assert new_model.is_legal(table.q[table.reached]).all()
    kept = old.reached & table.reached & (table.reason == Reason.REACHED)
    same = (table.q10 == old.q10).all(axis=-1)
    assert same[kept].mean() > 0.5 and table.meta["incremental"]["retrained"] == report.retrained
