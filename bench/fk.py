"""Forward kinematics, clearance and Jacobian speed, compiled (numba) and numpy side by side.

Prints one JSON object. Every figure is measured `--repeats` times in this run and given as
median, min and max, so the machine's noise is visible next to it: throughput in
configurations per second on one core (batch shape leading, one call per batch; by elapsed
time and by this process's CPU time, which differ when other processes share the machine),
latency of one scalar call in microseconds (the median of many single calls per repeat).

    python bench/fk.py [--batch 100000] [--repeats 5]

The numpy fallback is the same code with `emma.arm._kernels.AVAILABLE` off (as EMMA_NUMBA=0);
its batches are smaller where it is slow, which does not change a per-second figure much.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from emma import default_model
from emma.arm import _kernels

GOALS = {
    "tcp_per_s": 1_000_000,
    "clearance_per_s": 100_000,
    "tcp_scalar_us": 20.0,
}
"""The goals of the issue, for the compiled path: at least / at least / at most."""


def _summary(values: list[float], digits: int) -> dict[str, float]:
    return {
        "median": round(statistics.median(values), digits),
        "min": round(min(values), digits),
        "max": round(max(values), digits),
    }


def throughput(
    function: Callable[[np.ndarray], Any], q: np.ndarray, repeats: int
) -> dict[str, Any]:
    """Configurations per second of `function(q)` for a batch q (N, 20), over the repeats.

    "wall" divides by the elapsed time; "cpu" by this process's CPU time, which is what one
    core delivers when other processes share the machine (the load average says how much).
    """
    function(q[:8])  # compile / warm up outside the timing
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        function(q)
        wall.append(len(q) / (time.perf_counter() - start))
        cpu.append(len(q) / max(time.process_time() - start_cpu, 1e-9))
    return {"wall": _summary(wall, 0), "cpu": _summary(cpu, 0)}


def latency_us(
    function: Callable[[np.ndarray], Any], q: np.ndarray, repeats: int, calls: int
) -> dict[str, float]:
    """Median microseconds of one call `function(q_k)` with q_k (20,), per repeat."""
    for k in range(50):
        function(q[k])
    medians = []
    clock = time.perf_counter_ns
    for _ in range(repeats):
        samples = []
        for k in range(calls):
            row = q[k]
            start = clock()
            function(row)
            samples.append(clock() - start)
        medians.append(statistics.median(samples) / 1000.0)
    return _summary(medians, 2)


def run_path(compiled: bool, q: np.ndarray, repeats: int, calls: int) -> dict[str, Any]:
    """All figures with the compiled kernels on or off."""
    model = default_model()
    saved = _kernels.AVAILABLE
    _kernels.AVAILABLE = compiled and saved
    try:
        # The numpy clearance walks 55 link pairs in numpy per call: a smaller batch is enough.
        slow = q if compiled else q[: max(len(q) // 10, 1000)]
        return {
            "kernels": "numba" if _kernels.AVAILABLE else "numpy",
            "tcp_per_s": throughput(model.tcp, q, repeats),
            "chain_points_per_s": throughput(model.chain_points, q, repeats),
            "clearance_per_s": throughput(model.clearance, slow, repeats),
            "clearance_batch": len(slow),
            "jacobian_per_s": throughput(model.jacobian, slow, repeats),
            "tcp_scalar_us": latency_us(model.tcp, q, repeats, calls),
            "chain_points_scalar_us": latency_us(model.chain_points, q, repeats, calls),
            "jacobian_scalar_us": latency_us(model.jacobian, q, repeats, calls),
            "clearance_scalar_us": latency_us(model.clearance, q, repeats, calls),
        }
    finally:
        _kernels.AVAILABLE = saved


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=100_000, help="configurations per batch")
    parser.add_argument("--repeats", type=int, default=5, help="measurements of each figure")
    parser.add_argument("--calls", type=int, default=2000, help="scalar calls per repeat")
    args = parser.parse_args(argv)
    if args.batch < 1000 or args.repeats < 1 or args.calls < 100:
        parser.error("need --batch >= 1000, --repeats >= 1, --calls >= 100")

    model = default_model()
    rng = np.random.default_rng(0)
    q = rng.uniform(model.lower, model.upper, (args.batch, 20))
    paths = {"numba": run_path(True, q, args.repeats, args.calls)} if _kernels.AVAILABLE else {}
    paths["numpy"] = run_path(False, q, args.repeats, args.calls)

    figures: dict[str, Any] = {
        "benchmark": "fk",
        "batch": args.batch,
        "repeats": args.repeats,
        "scalar_calls_per_repeat": args.calls,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "numba": _numba_version(),
            "cpu": platform.processor() or platform.machine(),
            "cpus_visible": os.cpu_count(),
            "load_average_1min": round(os.getloadavg()[0], 2),
        },
        **paths,
    }
    best = paths.get("numba", paths["numpy"])
    goals: dict[str, Any] = {}
    for name, goal in GOALS.items():
        if name.endswith("_us"):
            median = best[name]["median"]
            goals[name] = {"goal_at_most": goal, "median": median, "met": median <= goal}
        else:
            wall, cpu = best[name]["wall"]["median"], best[name]["cpu"]["median"]
            goals[name] = {
                "goal_at_least": goal,
                "median_wall": wall,
                "median_cpu": cpu,
                "met_wall": wall >= goal,
                "met_cpu": cpu >= goal,
            }
    figures["goals"] = goals
    json.dump(figures, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


def _numba_version() -> str | None:
    try:
        import numba
    except ImportError:
        return None
    return str(numba.__version__)


if __name__ == "__main__":
    sys.exit(main())
