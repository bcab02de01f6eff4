"""Training that scales out: tiled training on 1 and 2 workers, the process pool against
Ray, the whole tank's 3-D table at 1 ft, and a projection to a 64-core cluster.

Prints one JSON object (bench/results/scale.json). In one run:

- scaling: the ring r 15..36 ft, z 1..29 ft at 1.5 ft (28 272 nodes, 32 tiles of
  `emma.training.tiles.DEFAULT_TILE_NODES`) trained with the default schedule by the untiled
  trainer (the peer) and tiled on `local` and `ray` with 1 and 2 workers: seconds, nodes
  per second, scaling efficiency (nodes/s at 2 workers over twice that at 1), Ray's
  overhead over the pool on the same work (whole run, and its cluster's start apart), and
  whether every run gave the same table bit for bit;
- whole tank: the ring at 1 ft (97 324 nodes) tiled on `local` with every core: seconds,
  nodes reached, the largest TCP error of a reached node, neighbour steps across tile edges
  and inside tiles (`--skip-whole` leaves it out);
- projection: the whole-tank run's measured cost of every step (seconds, bytes sent and
  returned) replayed by a list scheduler over the task graph on 1 to 64 workers, each
  step paying Ray's measured per-task overhead and its halo traffic at 1 Gbit/s; checked
  against the measured 2-worker run (the ratio of projected to measured), with the
  critical path (the time no number of workers can beat).

    python bench/scale.py [--skip-whole] [--save-table PATH]
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from emma.arm.model import default_model  # noqa: E402
from emma.tables.grid import annulus_grid  # noqa: E402
from emma.tables.table import Table  # noqa: E402
from emma.training.backends import make_backend  # noqa: E402
from emma.training.tile import Step  # noqa: E402
from emma.training.tiles import edge_smoothness, plan_steps, plan_tiles, train_tiled  # noqa: E402
from emma.training.trainer import train  # noqa: E402

NETWORK_BYTES_PER_S = 1e9 / 8  # 1 Gbit/s between the driver and a cluster node
WORKERS = (1, 2, 4, 8, 16, 32, 64)


def _figures(table: Table, seconds: float) -> dict[str, Any]:
    stats = table.stats()
    return {
        "seconds": round(seconds, 1),
        "nodes_inside": stats["n_inside"],
        "nodes_reached": stats["n_reached"],
        "nodes_per_s": round(stats["n_inside"] / seconds, 1),
        "tcp_error_max_in": round(stats["tcp_error_max_in"], 3),
        "neighbour_step_mean_deg": round(stats["neighbour_step_mean_deg"], 2),
        "neighbour_step_max_deg": round(stats["neighbour_step_max_deg"], 1),
    }


def _ray_start_s(workers: int) -> float:
    """Seconds to start (and stop) a local Ray cluster of `workers` CPUs."""
    import ray

    start = time.perf_counter()
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)

    @ray.remote
    def nothing() -> int:
        return 0

    ray.get(nothing.remote())
    seconds = time.perf_counter() - start
    ray.shutdown()
    return seconds


def _ray_task_overhead_s() -> float:
    """Median round trip of an empty Ray task on a running local cluster (s)."""
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)

    @ray.remote
    def nothing() -> int:
        return 0

    ray.get([nothing.remote() for _ in range(20)])  # workers up
    times = []
    for _ in range(200):
        start = time.perf_counter()
        ray.get(nothing.remote())
        times.append(time.perf_counter() - start)
    ray.shutdown()
    return float(np.median(times))


def scaling() -> tuple[dict[str, Any], float]:
    model = default_model()
    grid = annulus_grid((15.0, 36.0), (1.0, 29.0), 1.5, model=model, name="ring-1.5ft")
    out: dict[str, Any] = {"grid": {"nodes_inside": grid.n_inside, **plan_tiles(grid).describe()}}
    start = time.perf_counter()
    peer = train(model, grid, seed=0)
    out["untiled"] = _figures(peer, time.perf_counter() - start)
    tables: dict[str, Table] = {}
    for kind in ("local", "ray"):
        for workers in (1, 2):
            start = time.perf_counter()
            table = train_tiled(model, grid, seed=0, backend=make_backend(kind, workers=workers))
            seconds = time.perf_counter() - start
            tables[f"{kind}_{workers}"] = table
            out[f"{kind}_{workers}"] = _figures(table, seconds)
    for kind in ("local", "ray"):
        one, two = out[f"{kind}_1"]["nodes_per_s"], out[f"{kind}_2"]["nodes_per_s"]
        out[f"{kind}_efficiency_2_workers"] = round(two / (2 * one), 3)
    first = next(iter(tables.values()))
    out["identical_tables"] = all(
        np.array_equal(t.q10, first.q10) and np.array_equal(t.reached, first.reached)
        for t in tables.values()
    )
    ray_start = {w: round(_ray_start_s(w), 2) for w in (1, 2)}
    overhead = _ray_task_overhead_s()
    for workers in (1, 2):
        ray_s, local_s = out[f"ray_{workers}"]["seconds"], out[f"local_{workers}"]["seconds"]
        out[f"ray_over_local_{workers}_workers"] = {
            "whole_run": round(ray_s / local_s, 3),
            "cluster_start_s": ray_start[workers],
            "without_cluster_start": round((ray_s - ray_start[workers]) / local_s, 3),
        }
    out["ray_task_round_trip_ms"] = round(overhead * 1e3, 3)
    out["tiled_over_untiled_1_worker"] = round(
        out["local_1"]["seconds"] / out["untiled"]["seconds"], 3
    )
    return out, overhead


def whole_tank() -> tuple[dict[str, Any], Table]:
    model = default_model()
    grid = annulus_grid((15.0, 36.0), (1.0, 29.0), 1.0, model=model, name="ring-1ft")
    workers = os.cpu_count() or 1
    start = time.perf_counter()
    table = train_tiled(model, grid, seed=0, backend=make_backend("local", workers=workers))
    seconds = time.perf_counter() - start
    reached = table.reached
    error_in = np.nanmax(table.error_ft[reached]) * 12.0
    out = {
        "workers": workers,
        **plan_tiles(grid).describe(),
        **_figures(table, seconds),
        "every_reached_node_within_1_in": bool(error_in <= 1.0),
        "edges": edge_smoothness(table),
        "goal_seconds": 600,
    }
    return out, table


def _simulate(
    steps: dict[Step, tuple[Step, ...]],
    cost: dict[Step, float],
    workers: int,
) -> float:
    """Makespan (s) of the task graph on `workers` by list scheduling, in plan order."""
    waiting = {s: set(after) for s, after in steps.items()}
    followers: dict[Step, list[Step]] = {s: [] for s in steps}
    for s, after in steps.items():
        for a in after:
            followers[a].append(s)
    ready = sorted(s for s, after in waiting.items() if not after)
    running: list[tuple[float, Step]] = []
    now, free = 0.0, workers
    while ready or running:
        while ready and free:
            step = ready.pop(0)
            heapq.heappush(running, (now + cost[step], step))
            free -= 1
        now, done = heapq.heappop(running)
        free += 1
        for f in followers[done]:
            waiting[f].discard(done)
            if not waiting[f]:
                ready.append(f)
        ready.sort()
    return now


def _critical_path(steps: dict[Step, tuple[Step, ...]], cost: dict[Step, float]) -> float:
    """The longest chain of dependent steps (s): a lower bound on any makespan."""
    finish: dict[Step, float] = {}
    remaining = dict(steps)
    while remaining:
        for s, after in list(remaining.items()):
            if all(a in finish for a in after):
                finish[s] = cost[s] + max((finish[a] for a in after), default=0.0)
                del remaining[s]
    return max(finish.values())


def projection(
    table: Table, measured_s: float, measured_workers: int, overhead_s: float
) -> dict[str, Any]:
    tiling = plan_tiles(table.grid)
    steps = plan_steps(tiling)
    costs = table.meta["tiling"]["step_costs"]
    compute = {Step(int(c[0]), int(c[1])): float(c[2]) for c in costs}
    traffic = {Step(int(c[0]), int(c[1])): (int(c[3]) + int(c[4])) for c in costs}
    cluster = {s: compute[s] + overhead_s + traffic[s] / NETWORK_BYTES_PER_S for s in steps}
    check = _simulate(steps, compute, measured_workers)
    total = sum(compute.values())
    out: dict[str, Any] = {
        "steps": len(steps),
        "compute_s_sum": round(total, 1),
        "halo_traffic_mb": round(sum(traffic.values()) / 1e6, 1),
        "per_step_s_median": round(float(np.median(list(compute.values()))), 2),
        "per_step_s_max": round(max(compute.values()), 2),
        "critical_path_s": round(_critical_path(steps, cluster), 1),
        "check": {
            "workers": measured_workers,
            "projected_s": round(check, 1),
            "measured_s": round(measured_s, 1),
            "projected_over_measured": round(check / measured_s, 3),
        },
        "cluster": {},
    }
    for workers in WORKERS:
        makespan = _simulate(steps, cluster, workers)
        out["cluster"][str(workers)] = {
            "seconds": round(makespan, 1),
            "speedup_over_1": None,
            "efficiency": None,
        }
    one = out["cluster"]["1"]["seconds"]
    for workers in WORKERS:
        entry = out["cluster"][str(workers)]
        entry["speedup_over_1"] = round(one / entry["seconds"], 2)
        entry["efficiency"] = round(one / entry["seconds"] / workers, 3)
    out["smaller_tiles"] = _smaller_tiles(table, tiling, compute, traffic, overhead_s)
    return out


def _smaller_tiles(
    table: Table,
    tiling: Any,
    compute: dict[Step, float],
    traffic: dict[Step, int],
    overhead_s: float,
) -> dict[str, Any]:
    """The same projection for smaller tiles (what a cluster would use: more tiles per
    wave, a shorter critical path): each step's cost in proportion to its nodes, at the
    measured seconds per node of its kind (stage 1 of an anchor tile, other stage 1s,
    stage 2s), its bytes from a line fitted to the measured ones."""
    sizes = {t.number: t.n_inside for t in tiling.tiles}
    anchors = {t.number for t in tiling.tiles if not t.halo_from}

    def kind(step: Step) -> tuple[int, bool]:
        return step.stage, step.stage == 1 and step.number in anchors

    fits: dict[tuple[int, bool], tuple[float, float]] = {}
    for key in {kind(s) for s in compute}:
        chosen = [s for s in compute if kind(s) == key]
        nodes = sum(sizes[s.number] for s in chosen)
        fits[key] = (0.0, sum(compute[s] for s in chosen) / max(nodes, 1))
    n_all = np.array([sizes[s.number] for s in traffic], dtype=float)
    d, c = np.polyfit(n_all, np.array(list(traffic.values()), dtype=float), 1)
    out: dict[str, Any] = {
        "ms_per_node": {
            f"stage{k[0]}{'_anchor' if k[1] else ''}": round(b * 1e3, 3)
            for k, (_, b) in sorted(fits.items())
        },
    }
    for tile_nodes in (500, 250):
        small = plan_tiles(table.grid, tile_nodes)
        steps = plan_steps(small)
        size = {t.number: t.n_inside for t in small.tiles}
        first = {t.number for t in small.tiles if not t.halo_from}
        cost = {}
        for step in steps:
            key = (step.stage, step.stage == 1 and step.number in first)
            a, b = fits.get(key, fits[(step.stage, False)])
            moved = max(c + d * size[step.number], 0.0)
            cost[step] = a + b * size[step.number] + overhead_s + moved / NETWORK_BYTES_PER_S
        base = _simulate(steps, cost, 1)
        out[str(tile_nodes)] = {
            "tiles": len(small.tiles),
            "waves": small.waves,
            "critical_path_s": round(_critical_path(steps, cost), 1),
            "cluster": {
                str(w): {
                    "seconds": round(_simulate(steps, cost, w), 1),
                    "efficiency": round(base / _simulate(steps, cost, w) / w, 3),
                }
                for w in (1, 16, 64)
            },
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-whole", action="store_true")
    parser.add_argument(
        "--save-table", type=Path, default=None, help="also write the whole-tank table here"
    )
    args = parser.parse_args()
    result: dict[str, Any] = {
        "benchmark": "scale",
        "command": "python bench/scale.py" + (" --skip-whole" if args.skip_whole else ""),
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_1min_at_start": round(os.getloadavg()[0], 2),
        },
    }
    result["scaling"], overhead = scaling()
    print(json.dumps({"scaling": result["scaling"]}), file=sys.stderr, flush=True)
    if not args.skip_whole:
        result["whole_tank"], table = whole_tank()
        print(json.dumps({"whole_tank": result["whole_tank"]}), file=sys.stderr, flush=True)
        if args.save_table is not None:
            from emma.tables.table import save_table

            save_table(table, args.save_table)
        result["projection"] = projection(
            table, result["whole_tank"]["seconds"], result["whole_tank"]["workers"], overhead
        )
    result["machine"]["load_average_1min_at_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
