"""bench/drive.py runs: a short run on sim and over OPC UA prints its figures and goals."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_drive_benchmark_prints_the_tick_the_round_trip_the_estop_and_the_stall() -> None:
    # The suite loads the machine: a generous feedback timeout (the bench's own figures use
    # the station's 35 ms), so that the link is lost only where the bench stalls it.
    done = subprocess.run(
        [sys.executable, str(REPO / "bench" / "drive.py"), "--stops", "2", "--seconds", "2",
         "--scenarios", "sim,opcua", "--feedback-timeout-ms", "300"],
        capture_output=True, text=True, timeout=600, cwd=REPO,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout)
    sim, opcua = result["scenarios"]["sim"], result["scenarios"]["opcua"]
    assert sim["round_trip_ms"] is None and sim["stall_to_stop_ms"] is None
    assert sim["estops"] == 2 and opcua["estops"] == 2
    assert opcua["round_trip_ms"]["n"] > 0 and opcua["stall_to_stop_ms"]["n"] == 2
    assert all(text.startswith("DRIVE LINK LOST") for text in opcua["said"])
    assert set(result["goals"]) == {
        "tick_p99_le_22ms", "no_missed_tick", "round_trip_p99_le_5ms",
        "estop_to_drives_p99_le_30ms", "stall_to_stop_le_3_ticks",
    }  # fmt: skip
