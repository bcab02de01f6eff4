"""The parts of a training run on their own: its state and reports (`RunState`), seeding
(`Seeder`) and co-evolution (`Smoother`), on small grids."""

from __future__ import annotations

import numpy as np
import pytest

from emma import CancelledError, default_model
from emma.tables.grid import plane_grid, volume_grid
from emma.training.profiles import get_profile
from emma.training.run import RunState
from emma.training.seeding import Seeder
from emma.training.settings import TrainerSettings, TrainingProgress
from emma.training.smoothing import Smoother
from emma.training.trainer import _Run

MODEL = default_model()


def run_on(grid, **kwargs) -> _Run:  # type: ignore[no-untyped-def]
    return _Run(MODEL, grid, get_profile("default"), TrainerSettings(), 0, None, None, **kwargs)


def test_a_run_is_its_state_its_seeding_and_its_smoothing() -> None:
    assert issubclass(_Run, Seeder) and issubclass(_Run, Smoother)
    assert issubclass(Seeder, RunState) and issubclass(Smoother, RunState)
    # Each phase is in one part: no method is defined twice along the way.
    for part in (Seeder, Smoother):
        assert not set(vars(part)) & {n for n in vars(RunState) if not n.startswith("__")}


def test_reports_count_passes_and_a_cancel_stops_the_run() -> None:
    updates: list[TrainingProgress] = []
    asked = []
    run = _Run(
        MODEL,
        plane_grid((24, 30), (10, 16), 3.0, model=MODEL),
        get_profile("default"),
        TrainerSettings(),
        0,
        updates.append,
        lambda: bool(asked.append(1)) or len(asked) >= 2,
    )
    run.report("seed")
    assert [u.pass_number for u in updates] == [1] and updates[0].phase == "seed"
    assert updates[0].nodes_total == run.batch.size and updates[0].nodes_reached == 0
    with pytest.raises(CancelledError, match="cancelled during solve after 2 passes"):
        run.report("solve")


def test_spread_picks_the_middle_first_then_the_farthest() -> None:
    run = run_on(plane_grid((15, 36), (1, 29), 3.0, model=MODEL))
    pending = np.arange(run.batch.size)
    assert np.array_equal(run.spread(pending[:3], 5), pending[:3])  # fewer: all of them
    chosen = run.spread(pending, 3)
    points = run.batch.targets
    middle = np.argmin(np.linalg.norm(points - np.median(points, axis=0), axis=1))
    assert chosen[0] == middle and len(set(chosen)) == 3
    far = np.linalg.norm(points - points[middle], axis=1)
    assert far[chosen[1]] == far.max()


def test_levels_are_the_breadth_first_distance_over_allowed_nodes() -> None:
    run = run_on(plane_grid((15, 36), (1, 29), 3.0, model=MODEL))
    everyone = np.ones(run.batch.size, dtype=bool)
    level = run._levels(np.array([0]), everyone)
    neighbours = run.hood.neighbours[0]
    assert level[0] == 0 and np.all(level[neighbours[neighbours >= 0]] == 1)
    assert level.max() > 1 and np.all(level >= 0)
    blocked = everyone.copy()
    blocked[neighbours[neighbours >= 0]] = False
    alone = run._levels(np.array([0]), blocked)
    assert alone[0] == 0 and np.all(alone[neighbours[neighbours >= 0]] == -1)


def test_a_configuration_carried_round_the_tank_turns_only_the_mast() -> None:
    run = run_on(volume_grid((24, 27), (-3, 3), (12, 12), 3.0, model=MODEL))
    rng = np.random.default_rng(1)
    run.batch.q[:] = rng.uniform(-0.3, 0.3, run.batch.q.shape)
    index, sources = np.array([0, 1]), np.array([[1, 2], [0, 2]])
    carried = run.carried_round(index, sources)
    turn = run.mast[index][:, None] - run.mast[sources]
    np.testing.assert_allclose(carried[..., 0], run.batch.q[sources][..., 0] + turn, atol=1e-12)
    np.testing.assert_array_equal(carried[..., 1:], run.batch.q[sources][..., 1:])


def test_a_node_smoothing_pushed_out_of_tolerance_gets_its_configuration_back() -> None:
    run = run_on(plane_grid((24, 30), (10, 16), 3.0, model=MODEL))
    run.solve()
    reached = run.reached()
    assert reached.sum() >= 2
    run.hood.members = reached
    snapshot = run.batch.q.copy()
    node = int(np.flatnonzero(reached)[0])
    pushed = snapshot[node] + 0.3
    run.batch.commit(
        np.array([node]),
        pushed[None],
        run.batch.evaluate(pushed[None], np.array([node])),
        np.ones(1, bool),
    )
    assert not run.reached()[node]
    run._restore_lost(snapshot)
    assert run.reached()[node] and run.reverted == 1
    np.testing.assert_array_equal(run.batch.q[node], snapshot[node])
