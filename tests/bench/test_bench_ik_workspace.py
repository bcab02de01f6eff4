"""bench/ik.py's workspace figures are all there and consistent, on a few targets (no
figure is judged here: the goals are the benchmark's, on 4 000 targets)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np

from emma import default_model, load_table

ROOT = Path(__file__).resolve().parents[2]


def _bench_ik():
    spec = importlib.util.spec_from_file_location("bench_ik", ROOT / "bench" / "ik.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_ik"] = module
    spec.loader.exec_module(module)
    return module


def test_the_workspace_section_reports_shares_latency_nearest_points_jumps_and_floors() -> None:
    bench = _bench_ik()
    model = default_model()
    table = load_table(ROOT / "tables" / "default.npz", model)
    figures = bench.workspace(model, table, 300, np.random.default_rng(3), 1, 3)
    answered = figures["answered_share"]
    assert 0.8 < answered["hull_only"] <= answered["with_continuation"] <= 1.0
    refused = figures["refused_but_reachable_share"]
    assert 0.0 <= refused["with_continuation"] <= refused["hull_only"]
    assert figures["answered_before_refused_after"] == 0
    extrapolated = figures["extrapolated"]
    assert extrapolated["legal"] and extrapolated["latency_us"]["p99"] > 0
    assert extrapolated["error_in"]["max"] < 1e-4
    unreachable = figures["unreachable"]
    assert unreachable["nearest_legal"]
    assert unreachable["nearest_over_0.1_in_beyond_exhaustive"] >= 0
    jumps = figures["continuity"]["paths_with_a_jump"]
    assert set(jumps) == {"in_seam_cells", "elsewhere"}
    assert sum(jumps.values()) <= extrapolated["hull_distance_ft"]["n"]
    listed = figures["continuity"]["jumps"]
    assert len(listed) == sum(jumps.values())
    assert sum(j["in_seam_cell"] for j in listed) == jumps["in_seam_cells"]
    assert all(j["step_deg"] > 0.1 and len(j["target_grid_ft"]) == 2 for j in listed)
    # Our answers are one joint path to each end, so the floor is never above their steps.
    floor = figures["continuity"]["floor"]
    assert floor["paths"] == extrapolated["hull_distance_ft"]["n"]
    ratio = floor["beyond_max_over_floor"]
    assert ratio["n"] == floor["paths"] and (ratio["n"] == 0 or ratio["median"] >= 1.0)
    assert 0 <= floor["paths_where_no_ik_matches_inside"] <= floor["paths"]
    # The same in the limiter's time per step (the velocity limits): also never below.
    timed = figures["continuity"]["limiter_time"]
    assert timed["paths"] == floor["paths"]
    over = timed["beyond_over_floor"]
    assert over["n"] == timed["paths"] and (over["n"] == 0 or over["median"] >= 1.0)
    assert 0 <= timed["paths_beyond_no_slower_than_inside"] <= timed["paths"]
    # The floor is never above ours, so where ours is no slower than inside, so is it.
    floor_no_slower = timed["paths_floor_beyond_no_slower_than_inside"]
    assert timed["paths_beyond_no_slower_than_inside"] <= floor_no_slower <= timed["paths"]
    # Inside too: our answers are a joint path from the start to the last inside answer.
    inside = timed["inside_over_floor"]
    assert inside["n"] <= timed["paths"] and (inside["n"] == 0 or inside["median"] >= 1.0)
    assert timed["floor_inside_ms"]["n"] == inside["n"]
