"""bench/abuse.py runs against a real `emma serve` (with its UI) and prints the figures it
promises (two stops of the idle scenario: no figure is judged here, only that each is)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "abuse.py"


def test_abuse_benchmark_prints_the_stop_the_state_and_the_tick() -> None:
    result = subprocess.run(
        [sys.executable, str(BENCH), "--stops", "2", "--scenarios", "idle"],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    figures = json.loads(result.stdout)
    idle = figures["scenarios"]["idle"]
    for name in ("answer_ms", "latched_ms", "seen_ms"):
        assert idle[name]["n"] == 2 and 0 < idle[name]["p50"] <= idle[name]["max"]
    # The stop latches before its answer leaves.
    assert idle["latched_ms"]["max"] <= idle["answer_ms"]["max"]
    assert idle["state_ms"]["n"] > 0 and idle["ticks"] > 0
    assert set(idle["goals_met"]) >= {"answer_p99", "latched_p99", "state_p99", "no_missed_tick"}
    assert figures["neighbour"] is True
