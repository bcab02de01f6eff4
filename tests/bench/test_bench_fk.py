"""bench/fk.py runs and prints the figures it promises, for both kernel paths."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "fk.py"


def test_fk_benchmark_prints_json_with_both_paths_and_the_goals() -> None:
    args = ["--batch", "1000", "--repeats", "1", "--calls", "100"]
    result = subprocess.run(
        [sys.executable, str(BENCH), *args], capture_output=True, text=True, check=True
    )
    figures = json.loads(result.stdout)
    assert figures["batch"] == 1000 and figures["repeats"] == 1
    assert "numpy" in figures  # "numba" too, unless EMMA_NUMBA=0
    for path in [p for p in ("numba", "numpy") if p in figures]:
        for name in ("tcp_per_s", "chain_points_per_s", "clearance_per_s", "jacobian_per_s"):
            rates = figures[path][name]
            assert 0 < rates["cpu"]["min"] <= rates["cpu"]["median"] <= rates["cpu"]["max"]
            assert 0 < rates["wall"]["min"] <= rates["wall"]["median"] <= rates["wall"]["max"]
        assert figures[path]["tcp_scalar_us"]["median"] > 0
    assert set(figures["goals"]) == {"tcp_per_s", "clearance_per_s", "tcp_scalar_us"}
