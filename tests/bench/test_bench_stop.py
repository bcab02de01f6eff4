"""bench/stop.py runs against a real `emma serve` and prints the figures it promises
(two stops of the idle scenario: no figure is judged here, only that each is there)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "stop.py"


def test_stop_benchmark_prints_latencies_and_tick_timing() -> None:
    result = subprocess.run(
        [sys.executable, str(BENCH), "--stops", "2", "--scenarios", "idle"],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    figures = json.loads(result.stdout)
    idle = figures["scenarios"]["idle"]
    for name in ("to_controller_ms", "to_tick_ms", "answer_ms"):
        assert idle[name]["n"] == 2 and 0 < idle[name]["p50"] <= idle[name]["max"]
    # The stop reaches the controller before the tick that acts on it, and the answer
    # comes after that tick.
    assert idle["to_controller_ms"]["max"] <= idle["to_tick_ms"]["max"] <= idle["answer_ms"]["max"]
    assert idle["ticks"] > 0 and idle["tick_period_ms"]["n"] == idle["ticks"]
    assert set(idle["goals_met"]) >= {"to_tick_p99", "answer_p99", "no_missed_tick"}
