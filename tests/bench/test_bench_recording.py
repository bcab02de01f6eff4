"""bench/recording.py runs: a short run prints the ring's publish cost against the board's,
a recording's size per hour, and the replay's open, seek and frame-rate figures."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_recording_benchmark_prints_the_publish_the_size_and_the_replays_figures() -> None:
    done = subprocess.run(
        [sys.executable, str(REPO / "bench" / "recording.py"), "--parts", "publish,hour",
         "--publishes", "2000", "--hour-states", "600", "--seeks", "5", "--play-seconds", "0.5"],
        capture_output=True, text=True, timeout=600, cwd=REPO,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout)
    publish, hour = result["publish"], result["hour"]
    assert publish["ring_publish_us"]["n"] == publish["board_publish_us"]["n"] == 2000
    assert 500 < publish["state_bytes"] < 64 * 1024
    assert hour["states"] == 600 and hour["mb_per_hour_at_50hz"] > 0
    assert hour["seek_ms"]["n"] == 5 and hour["open_ms"] > 0 and hour["open_cold_ms"] > 0
    assert set(hour["fps"]) == {"1x", "10x"}
    assert set(result["goals_met"]) == {"publish_p99_under_0.1_ms", "seek_p99_under_200_ms"}
