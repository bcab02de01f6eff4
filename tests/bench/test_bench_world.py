"""bench/world.py prints the figures it promises (one repeat, no training: no figure is
judged here, only that each is there and the path goes round the pipe legally)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "world.py"


def test_world_benchmark_prints_clearance_planning_and_ticks() -> None:
    done = subprocess.run(
        [sys.executable, str(BENCH), "--repeats", "1", "--skip-training", "--quick"],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    result = json.loads(done.stdout)
    for name in ("empty", "objects", "waste", "world"):
        assert result["clearance"][name]["per_s_batch_1000"]["median"] > 0
    planning = result["planning"]
    assert planning["routed"] and planning["reaches_target"]
    assert planning["min_tank_clearance_ft"] >= planning["legal_clearance_ft"]
    assert planning["tcp_to_contents_min_ft"] >= planning["tcp_margin_ft"]
    assert result["ticks"]["world"]["tick_ms_p99"]["median"] > 0
    assert "training" not in result
    run = result["sweep"]["run_standoff_2.5_ft"]
    assert run["status"] == "finished" and run["tank_clearance_min_ft"] > 0, run
    assert result["sweep"]["patch"]["standoff_2.5_ft"]["coverage"] > 0.5
