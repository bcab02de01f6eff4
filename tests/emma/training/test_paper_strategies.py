"""The paper's co-evolution strategies do, pass by pass, what their rules say: (a) the
penalty drops and no node's distance worsens; (b) the penalty drops and every node stays
within the relaxed distance; (c) the penalty and the fitness both improve. Properties of
the update rules on a small grid from one independent table, not timings."""

from __future__ import annotations

import itertools
from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from emma import default_model
from emma.tables.grid import plane_grid
from emma.tables.table import Table, neighbour_penalty
from emma.training.trainer import TrainerSettings, TrainingProgress, WarmStart, train

MODEL = default_model()
GRID = plane_grid((15.0, 36.0), (1.0, 29.0), 3.0)  # 8 x 10 nodes
PAPER = TrainerSettings.preset("paper")


@cache
def independent() -> Table:
    """The paper's distance passes alone: the start every strategy shares."""
    return train(MODEL, GRID, settings=replace(PAPER, solve_passes=40, coevolution="none"))


def run(strategy: str, passes: int = 4) -> tuple[Table, list[TrainingProgress]]:
    start = independent()
    every = np.ones(GRID.shape, dtype=bool)
    seen: list[TrainingProgress] = []
    settings = replace(PAPER, solve_passes=1, coevolution=strategy, coevolution_passes=passes)
    table = train(
        MODEL,
        GRID,
        settings=settings,
        progress=seen.append,
        warm_start=WarmStart(start.q10, every, ~every),
    )
    return table, [p for p in seen if p.phase.startswith("coevolution")]


def paper_penalty(table: Table) -> float:
    reached = np.asarray(table.reached)
    return float(neighbour_penalty(GRID, table.q10, reached).sum())


@pytest.mark.parametrize("strategy", ["penalty_strict", "both"])
def test_each_pass_lowers_the_penalty_or_keeps_it(strategy: str) -> None:
    _, passes = run(strategy)
    assert len(passes) == 4
    # No node leaves the tolerance under these rules, so the members stay the same; and
    # against fixed neighbours (checkerboard order) a kept move only lowers a node's
    # penalty: their sum cannot rise.
    assert len({p.nodes_reached for p in passes}) == 1
    penalties = [p.penalty_mean_rad for p in passes]
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(penalties))


def test_a_the_distance_never_worsens() -> None:
    start = independent()
    table, passes = run("penalty_strict")
    distances = [p.mean_distance_ft for p in passes]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(distances))
    # No reached node left the tolerance: the rule never trades distance for penalty.
    assert np.asarray(table.reached)[np.asarray(start.reached)].all()
    assert paper_penalty(table) <= paper_penalty(start) + 1e-9


def test_b_nodes_stay_within_the_relaxed_distance() -> None:
    start = independent()
    table, _ = run("penalty_relaxed")
    reached = np.asarray(start.reached)
    bound = np.maximum(np.asarray(start.error_ft), PAPER.relaxed_distance_ft)
    assert np.all(np.asarray(table.error_ft)[reached] <= bound[reached] + 1e-9)
    assert paper_penalty(table) < paper_penalty(start)


def test_c_the_penalty_and_the_distance_both_improve() -> None:
    start = independent()
    table, passes = run("both")
    distances = [p.mean_distance_ft for p in passes]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(distances))
    assert paper_penalty(table) <= paper_penalty(start) + 1e-9
    reached = np.asarray(start.reached)
    assert np.all(np.asarray(table.error_ft)[reached] <= np.asarray(start.error_ft)[reached] + 1e-9)


def test_a_stalled_strategy_stops_before_its_passes_run_out() -> None:
    start = independent()
    every = np.ones(GRID.shape, dtype=bool)
    seen: list[TrainingProgress] = []
    settings = replace(
        PAPER,
        solve_passes=1,
        coevolution="penalty_strict",
        coevolution_passes=500,
        coevolution_stall_passes=3,
    )
    train(
        MODEL,
        GRID,
        settings=settings,
        progress=seen.append,
        warm_start=WarmStart(start.q10, every, ~every),
    )
    passes = [p for p in seen if p.phase.startswith("coevolution")]
    assert 3 <= len(passes) < 500
