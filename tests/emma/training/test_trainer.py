"""The trainer: a coarse table trained here, checked by independent FK; determinism,
schedules, progress and cancel."""

from __future__ import annotations

import dataclasses
import itertools
import time
from pathlib import Path

import numpy as np
import pytest

from emma import CancelledError, ConfigurationError, default_model
from emma.tables.grid import Grid, plane_grid, volume_grid
from emma.tables.table import Reason, Table, load_table, neighbour_step_deg, save_table
from emma.training.trainer import (
    COEVOLUTIONS,
    SCHEDULES,
    SEEDINGS,
    TrainerSettings,
    TrainingProgress,
    train,
)

MODEL = default_model()
TOLERANCE_FT = 1.0 / 12.0


@pytest.fixture(scope="module")
def coarse() -> tuple[Table, list[TrainingProgress], float]:
    """The default grid's extent at 3 ft spacing (8 x 10 nodes), default schedule."""
    updates: list[TrainingProgress] = []
    started = time.perf_counter()
    table = train(MODEL, plane_grid((15, 36), (1, 29), 3.0), seed=0, progress=updates.append)
    return table, updates, time.perf_counter() - started


def small_grid() -> Grid:
    return plane_grid((24, 33), (10, 19), 3.0)


def quick(**changes: object) -> TrainerSettings:
    """Short settings for the schedule tests."""
    base = {"solve_passes": 4, "coevolution_passes": 3, "sweeps_per_pass": 4}
    return TrainerSettings(**{**base, **changes})  # type: ignore[arg-type]


def test_coarse_table_reaches_every_node_within_tolerance_by_independent_fk(coarse) -> None:
    table, _, seconds = coarse
    assert seconds < 30.0
    nodes = table.nodes.reshape(-1, 3)
    q = table.q.reshape(-1, 20)
    reached = table.reached.reshape(-1)
    error = np.linalg.norm(MODEL.tcp(q) - nodes, axis=1)
    assert (error[reached] <= TOLERANCE_FT).all()
    assert MODEL.is_legal(q[reached]).all()
    assert MODEL.within_limits(q[reached]).all()
    np.testing.assert_allclose(table.error_ft.reshape(-1)[reached], error[reached], atol=1e-12)
    assert (q[:, 0] == 0.0).all()  # plane tables keep the mast at 0
    # Most of the cross-section is reachable; what is not has a reason from the second method.
    assert reached.sum() >= 60
    reasons = set(table.reason.reshape(-1)[~reached].tolist())
    assert reasons <= {Reason.OUT_OF_REACH, Reason.JOINT_LIMITS, Reason.TANK_CLEARANCE}


def test_coarse_table_metadata_says_how_it_was_made(coarse) -> None:
    table, _, _ = coarse
    meta = table.meta
    assert meta["model_hash"] == MODEL.hash
    assert meta["seed"] == 0
    assert meta["profile"]["name"] == "default"
    assert TrainerSettings.from_dict(dict(meta["settings"])) == TrainerSettings()
    assert meta["fk_evaluations"] > 0 and meta["duration_s"] > 0
    assert meta["stats"]["n_reached"] == int(table.reached.sum())


def test_coarse_table_round_trips_through_its_file(coarse, tmp_path: Path) -> None:
    table, _, _ = coarse
    loaded = load_table(save_table(table, tmp_path / "coarse"), MODEL)
    np.testing.assert_array_equal(loaded.q10, table.q10)
    np.testing.assert_array_equal(loaded.reason, table.reason)


def test_progress_is_reported_every_pass_with_counts(coarse) -> None:
    table, updates, _ = coarse
    assert [u.pass_number for u in updates] == list(range(1, len(updates) + 1))
    phases = {u.phase for u in updates}
    assert {"seed", "solve", "reachability", "coevolution:smooth", "done"} <= phases
    assert updates[-1].nodes_reached == int(table.reached.sum())
    assert updates[-1].nodes_total == table.grid.n_inside
    assert all(b.fk_evaluations >= a.fk_evaluations for a, b in itertools.pairwise(updates))


def test_same_seed_gives_the_same_table_bit_for_bit() -> None:
    first = train(MODEL, small_grid(), settings=quick(), seed=5)
    second = train(MODEL, small_grid(), settings=quick(), seed=5)
    for name in ("q10", "reached", "error_ft", "penalty", "reason"):
        assert getattr(first, name).tobytes() == getattr(second, name).tobytes()
    other = train(MODEL, small_grid(), settings=quick(), seed=6)
    assert other.q10.tobytes() != first.q10.tobytes()


@pytest.mark.parametrize("coevolution", COEVOLUTIONS)
def test_every_coevolution_strategy_runs_and_keeps_nodes_within_tolerance(coevolution) -> None:
    settings = quick(coevolution=coevolution)
    table = train(MODEL, small_grid(), settings=settings, seed=1)
    reached = table.reached.reshape(-1)
    assert reached.sum() >= 12
    error = np.linalg.norm(MODEL.tcp(table.q.reshape(-1, 20)) - table.nodes.reshape(-1, 3), axis=1)
    assert (error[reached] <= TOLERANCE_FT).all()


@pytest.mark.parametrize("seeding", SEEDINGS)
def test_every_seeding_runs(seeding) -> None:
    table = train(MODEL, small_grid(), settings=quick(seeding=seeding), seed=2)
    assert table.reached.sum() >= 12


@pytest.mark.parametrize("schedule", SCHEDULES)
def test_every_named_schedule_runs(schedule) -> None:
    settings = dataclasses.replace(
        TrainerSettings.preset(schedule), solve_passes=6, coevolution_passes=3
    )
    table = train(MODEL, small_grid(), settings=settings, seed=3)
    assert table.meta["settings"]["coevolution"] == settings.coevolution
    assert table.reached.sum() >= 8


@pytest.fixture(scope="module")
def two_ft() -> Table:
    """A 2-ft grid of the middle of the cross-section, default schedule."""
    return train(MODEL, plane_grid((21, 33), (8, 20), 2.0), settings=TrainerSettings(), seed=4)


def steps_deg(table: Table) -> np.ndarray:
    """Per node: the largest joint step to a reached neighbour (deg, mast excluded)."""
    return neighbour_step_deg(table.grid, table.q10, table.reached)[table.reached]


def test_coevolution_lowers_the_neighbour_steps(two_ft: Table) -> None:
    alone = train(MODEL, two_ft.grid, settings=TrainerSettings.preset("independent"), seed=4)
    assert two_ft.reached.sum() >= alone.reached.sum()
    assert steps_deg(two_ft).mean() < 0.5 * steps_deg(alone).mean()


def test_coevolution_leaves_no_neighbour_step_over_10_degrees_on_a_coarse_grid(
    two_ft: Table,
) -> None:
    assert two_ft.reached.sum() >= 40
    assert steps_deg(two_ft).max() <= 10.0


def test_coarse_table_steps_over_10_degrees_only_at_the_hook_seam_near_the_floor(
    coarse,
) -> None:
    """Near the floor close to the mast only a hook (stage 4 bent back, inward) reaches
    the nodes, higher up only a curl (bent outward): the two families of solutions are
    apart by more than 10 degrees (bench/branches.py), so the table has a seam there and
    nowhere else."""
    table, _, _ = coarse
    pairs = table.grid.neighbour_pairs
    q10 = table.q10.reshape(-1, 10)
    both = table.reached.reshape(-1)[pairs].all(axis=1)
    step = np.degrees(np.abs(q10[pairs[:, 0], 1:] - q10[pairs[:, 1], 1:]).max(axis=1))
    lower_end_z = table.nodes.reshape(-1, 3)[pairs, 2].min(axis=1)
    over = both & (step > 10.0)
    assert over.any()
    assert (lower_end_z[over] <= 7.0).all()
    assert table.meta["counters"]["seam_edges"] >= 1


def test_cancel_stops_between_passes_with_a_named_error() -> None:
    seen: list[int] = []

    def cancel() -> bool:
        return len(seen) >= 2

    with pytest.raises(CancelledError, match="cancelled"):
        train(
            MODEL, small_grid(), settings=quick(), progress=lambda u: seen.append(1), cancel=cancel
        )
    assert len(seen) == 2


def test_volume_grid_trains_the_mast_too() -> None:
    grid = volume_grid((24, 27), (-3, 3), (12, 12), 3.0, model=MODEL)
    table = train(MODEL, grid, settings=quick(), seed=0)
    reached = table.reached.reshape(-1)
    assert reached.sum() >= 4
    q = table.q.reshape(-1, 20)
    error = np.linalg.norm(MODEL.tcp(q) - table.nodes.reshape(-1, 3), axis=1)
    assert (error[reached] <= TOLERANCE_FT).all()
    nodes = table.nodes.reshape(-1, 3)[reached]
    assert np.abs(q[reached, 0]).max() > 0.0  # off-plane nodes turn the mast
    assert (nodes[:, 1] != 0).any()


def test_settings_are_validated_with_the_allowed_range() -> None:
    with pytest.raises(ConfigurationError, match=r"decay must be in 0\.5 \.\. 0\.9999"):
        TrainerSettings(decay=0.2)
    with pytest.raises(ConfigurationError, match="seeding must be one of"):
        TrainerSettings(seeding="magic")  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="whole number"):
        TrainerSettings(sweeps_per_pass=2.5)  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match=r"step_bound_deg must be in 0 \.\. 180 deg"):
        TrainerSettings(step_bound_deg=-1.0)
    with pytest.raises(ConfigurationError, match="plane_weight must be in"):
        TrainerSettings(plane_weight=1e6)
    with pytest.raises(ConfigurationError, match="unknown trainer settings"):
        TrainerSettings.from_dict({"sigma": 3})
    with pytest.raises(ConfigurationError, match="unknown schedule"):
        TrainerSettings.preset("fast")
    settings = TrainerSettings.preset("paper")
    assert TrainerSettings.from_dict(settings.to_dict()) == settings
    with pytest.raises(ConfigurationError, match="seed"):
        train(MODEL, small_grid(), seed=-1)
