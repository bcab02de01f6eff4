"""The tank's contents: clearance speed, the world table's training, paths round hardware.

Prints one JSON object (bench/results/world.json). In one run, on the example world
(worlds/example-tank.toml: five pipes and trees, a scanned waste surface) and, as the
peer in the same process, the empty tank:

- clearance: configurations per second in batches of 1 000 and the latency of one
  configuration (the tick's call), for the empty tank, the objects alone, the waste alone
  and the whole world; medians of `--repeats`;
- training: the example world's 3-D table (the ring r 15..36 ft, z 1..29 ft at 2 ft) from
  scratch: time, nodes reached, TCP error, neighbour steps; then one pipe moved 2 ft and
  the table retrained in full and incrementally (`emma.training.trainer.retrain_for_world`), the
  time ratio and both tables' figures (`--skip-training` to leave all that out);
- planning: a move whose straight line crosses a pipe, planned round it with the committed
  table: the first plan (which builds the table's contents-checked graph) and the median
  of the next ones; the path's length against the straight distance and its smallest
  clearance;
- ticks: the controller's computing time per tick following the same robotic moves in the
  empty tank and in the example world (in this process, stepped; bench/controller.py
  measures the real controller process);
- sweep: a raster over an 8 x 12 ft patch of the waste the arm reaches (and a wider
  14 x 16 ft one that reaches in towards the mast, where the arm's elbow would meet the
  waste) at standoffs of 2.5, 3 and 4 ft: lines, length, estimated duration, coverage,
  the line left out where the table cannot serve, the largest standoff error along the
  path, the gripper's angle from straight down; then the 2.5-ft sweep run by the
  controller from home (stepped, simulated time): its duration, the commanded TCP's
  largest distance from the raster, the gripper's angle, the smallest clearance.

    python bench/world.py [--repeats 5] [--skip-training] [--quick]

`--quick` (the suite's smoke run) plans each sweep at 2.5 ft only and runs a 4 x 4 ft
corner of the patch: the same code, a fifth of the time; its figures are not the
benchmark's.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from emma.arm.clearance import clearance_from_points, contents_distance  # noqa: E402
from emma.arm.model import Model  # noqa: E402
from emma.ik.table_ik import TableIK  # noqa: E402
from emma.motion.paths import plan_path  # noqa: E402
from emma.tables.grid import annulus_grid, tank_margin_ft  # noqa: E402
from emma.tables.table import load_table  # noqa: E402
from emma.training.trainer import retrain_for_world, train  # noqa: E402
from emma.world.file import load_world  # noqa: E402

WORLD = ROOT / "worlds" / "example-tank.toml"
TABLE = ROOT / "tables" / "example-tank.npz"
MOVED_PIPE = "transfer-pipe"
MOVED_BY_FT = (2.0, 0.0, 0.0)
"""The edit whose retraining is timed: one pipe moved 2 ft."""
MOVE = (np.array([18.79, 8.03, 18.0]), np.array([25.94, 11.61, 18.0]))
"""A move whose straight line runs through the slanted inlet pipe (its axis passes
(22.36, 9.82) at z 18 ft); both ends are answered by the table."""


def _summary(values: list[float], digits: int = 3) -> dict[str, float]:
    return {
        "median": round(statistics.median(values), digits),
        "min": round(min(values), digits),
        "max": round(max(values), digits),
    }


def _configurations(model: Model, n: int) -> np.ndarray:
    """Chain points of n random legal-range configurations with the TCP low in the tank
    (where the contents are near), as the trainer and the limiter see them."""
    rng = np.random.default_rng(0)
    kept: list[np.ndarray] = []
    while sum(len(k) for k in kept) < n:
        q = rng.uniform(model.lower, model.upper, size=(4 * n, 20))
        points = model.chain_points(q)
        tcp = points[:, -1]
        keep = (tcp[:, 2] > 0.5) & (tcp[:, 2] < 15.0) & (np.hypot(tcp[:, 0], tcp[:, 1]) < 36)
        kept.append(points[keep])
    return np.ascontiguousarray(np.concatenate(kept)[:n])


def clearance_speed(repeats: int) -> dict[str, Any]:
    world = load_world(WORLD)
    models = {
        "empty": Model(),
        "objects": replace(world, waste=None).model(),
        "waste": replace(world, objects=()).model(),
        "world": world.model(),
    }
    points = _configurations(models["world"], 1000)
    out: dict[str, Any] = {}
    for name, model in models.items():
        clearance_from_points(model, points[:8])  # compile / warm up
        rates, single = [], []
        for _ in range(repeats):
            start = time.perf_counter()
            clearance_from_points(model, points)
            rates.append(len(points) / (time.perf_counter() - start))
            times = []
            for k in range(200):
                one = points[k : k + 1]
                start = time.perf_counter()
                clearance_from_points(model, one)
                times.append(time.perf_counter() - start)
            single.append(statistics.median(times) * 1e6)
        out[name] = {"per_s_batch_1000": _summary(rates, 0), "single_us": _summary(single, 2)}
    out["world_over_empty_batch"] = round(
        out["empty"]["per_s_batch_1000"]["median"] / out["world"]["per_s_batch_1000"]["median"],
        2,
    )
    return out


def training() -> dict[str, Any]:
    model = load_world(WORLD).model()
    grid = annulus_grid(model=model, name="example-tank")
    start = time.perf_counter()
    table = train(model, grid, seed=0)
    seconds = time.perf_counter() - start
    full = _figures(model, table, seconds)
    # Move one pipe 2 ft and retrain: in full, and incrementally from the table above.
    world = load_world(WORLD)
    moved_world = world.with_object(world.object(MOVED_PIPE).moved(MOVED_BY_FT))
    moved = moved_world.model()
    start = time.perf_counter()
    retrained = train(moved, annulus_grid(model=moved, name="moved"), seed=0)
    full_moved = _figures(moved, retrained, time.perf_counter() - start)
    start = time.perf_counter()
    incremental, report = retrain_for_world(model, moved, table, seed=0)
    inc = _figures(moved, incremental, time.perf_counter() - start)
    return {
        "full": full,
        "moved_pipe": {"name": MOVED_PIPE, "by_ft": list(MOVED_BY_FT)},
        "full_after_move": full_moved,
        "incremental_after_move": {**inc, "report": report.to_dict()},
        "full_over_incremental_time": round(full_moved["seconds"] / inc["seconds"], 1),
    }


def _figures(model: Model, table: Any, seconds: float) -> dict[str, Any]:
    stats = table.stats()
    return {
        "nodes_inside": int(stats["n_inside"]),
        "nodes_reached": int(stats["n_reached"]),
        "seconds": round(seconds, 1),
        "nodes_per_s": round(stats["n_inside"] / seconds, 1),
        "tcp_error_max_in": round(float(stats["tcp_error_max_in"]), 3),
        "neighbour_step_mean_deg": round(float(stats["neighbour_step_mean_deg"]), 2),
        "neighbour_step_max_deg": round(float(stats["neighbour_step_max_deg"]), 1),
        "illegal_nodes": int((~model.is_legal(table.q[table.reached])).sum()),
    }


def planning(repeats: int) -> dict[str, Any]:
    model = load_world(WORLD).model()
    ik = TableIK(model, load_table(TABLE, model))
    start_point, target = MOVE
    start_q = ik.solve(start_point).q
    began = time.perf_counter()
    path = plan_path(ik, start_q, target)
    first = time.perf_counter() - began
    times = []
    for _ in range(max(repeats, 5)):
        began = time.perf_counter()
        path = plan_path(ik, start_q, target)
        times.append((time.perf_counter() - began) * 1000)
    s = np.linspace(0.0, path.length_ft, 4000)
    tcp_margin = float(contents_distance(model.tank, path.point_at(s)).min())
    return {
        "move_ft": [start_point.tolist(), target.tolist()],
        "straight_ft": round(float(np.linalg.norm(target - start_point)), 3),
        "path_ft": round(path.length_ft, 3),
        "routed": bool(path.routed),
        "reaches_target": bool(path.reaches_target),
        "first_plan_ms": round(first * 1000, 1),
        "plan_ms": _summary(times, 1),
        "min_tank_clearance_ft": round(path.min_tank_clearance_ft, 3),
        "legal_clearance_ft": model.arm.tank_clearance_ft,
        "tcp_to_contents_min_ft": round(tcp_margin, 3),
        "tcp_margin_ft": round(tank_margin_ft(model), 3),
    }


SWEEP_REGION = (22.0, 30.0, -6.0, 6.0)
"""An 8 x 12 ft patch of the waste the arm reaches, clear of the pipes."""
WIDE_REGION = (16.0, 30.0, -8.0, 8.0)
"""A 14 x 16 ft patch reaching in towards the mast: low there, the arm's elbow would
meet the waste, and the table leaves it out."""


QUICK_RUN_REGION = (22.0, 26.0, -2.0, 2.0)
"""`--quick`'s sweep run: a 4 x 4 ft corner of the patch."""


def sweep(quick: bool = False) -> dict[str, Any]:
    """Sweeps over patches of the example world's waste with the committed table."""
    from emma.motion.sweep import plan_sweep

    model = load_world(WORLD).model()
    ik = TableIK(model, load_table(TABLE, model))
    out: dict[str, Any] = {}
    for name, region in (("patch", SWEEP_REGION), ("wide", WIDE_REGION)):
        out[name] = {"region_ft": list(region)}
        for standoff in (2.5,) if quick else (2.5, 3.0, 4.0):
            began = time.perf_counter()
            plan = plan_sweep(ik, region, spacing_ft=1.0, standoff_ft=standoff)
            seconds = time.perf_counter() - began
            out[name][f"standoff_{standoff:g}_ft"] = {
                **_plan_figures(model, plan),
                "plan_s": round(seconds, 2),
            }
    region = QUICK_RUN_REGION if quick else SWEEP_REGION
    plan = plan_sweep(ik, region, spacing_ft=1.0, standoff_ft=2.5)
    out["run_standoff_2.5_ft"] = {"region_ft": list(region), **_run_sweep(model, ik, plan)}
    return out


def _plan_figures(model: Model, plan: Any) -> dict[str, Any]:
    from emma.motion.sweep import surface_height

    p = plan.points_ft
    t = np.linspace(0.0, 1.0, 40)[None, :, None]
    dense = (p[:-1, None] + t * (p[1:] - p[:-1])[:, None]).reshape(-1, 3)
    along = dense[:, 2] - surface_height(model.tank.waste, dense[:, 0], dense[:, 1])
    return {
        "lines": plan.lines,
        "length_ft": round(plan.length_ft, 1),
        "duration_s": round(plan.duration_s, 1),
        "coverage": round(plan.coverage, 4),
        "skipped_ft": round(plan.skipped_ft, 1),
        "standoff_error_max_in": round(float(np.abs(along - plan.standoff_ft).max()) * 12, 3),
        "gripper_down_deg_median": round(plan.gripper_down_deg[0], 1),
        "gripper_down_deg_max": round(plan.gripper_down_deg[1], 1),
    }


def _run_sweep(model: Model, ik: TableIK, plan: Any) -> dict[str, Any]:
    """The controller runs `plan` from home (stepped, simulated time)."""
    from scipy.spatial import cKDTree

    from emma.control.clock import FakeClock
    from emma.control.controller import Controller
    from emma.training.profiles import gripper_from_down_rad

    controller = Controller(model, ik, clock=FakeClock())
    controller.set_mode("robotic")
    controller.start_sweep(plan.points_ft)
    began = time.perf_counter()
    states = []
    for _ in range(round(3 * plan.duration_s * controller.rate_hz) + 3000):
        state = controller.run_ticks(1)
        states.append(state)
        if state.task is not None and not state.task.active:
            break
    seconds = time.perf_counter() - began
    task = states[-1].task
    running = [s for s in states if s.task is not None and s.task.status == "running"]
    tcp = np.array([s.tcp_commanded_ft for s in running])
    p = plan.points_ft
    dense = p[:-1, None] + np.linspace(0, 1, 20)[None, :, None] * np.diff(p, axis=0)[:, None]

    off, _ = cKDTree(dense.reshape(-1, 3)).query(tcp)
    q = np.array([s.q_commanded for s in running])
    down = np.degrees(gripper_from_down_rad(model.chain_points(q)))
    return {
        "status": None if task is None else task.status,
        "note": None if task is None else task.note,
        "task_length_ft": None if task is None else round(task.length_ft, 1),
        "approach_ft": None if task is None else round(task.approach_ft, 1),
        "run_s_simulated": round(len(running) / controller.rate_hz, 1),
        "estimated_s": round(plan.duration_s, 1),
        "tcp_off_raster_max_in": round(float(off.max()) * 12, 3),
        "gripper_down_deg_median": round(float(np.median(down)), 1),
        "tank_clearance_min_ft": round(min(s.tank_clearance_ft for s in states), 3),
        "ticks": len(states),
        "tick_ms_mean": round(seconds / len(states) * 1000, 2),
    }


def ticks(repeats: int) -> dict[str, Any]:
    """The controller's tick computing time (ms) following the same robotic moves in the
    empty tank (default table) and in the example world (its table), same process."""
    from emma.control.clock import FakeClock
    from emma.control.controller import Controller
    from emma.control.warmup import warm_up
    from emma.world.file import EMPTY

    cases = {
        "empty": (EMPTY, ROOT / "tables" / "default.npz"),
        "world": (load_world(WORLD), TABLE),
    }
    out: dict[str, Any] = {}
    for name, (world, table_path) in cases.items():
        model = world.model()
        ik = TableIK(model, load_table(table_path, model))
        warm_up(model, ik)
        p50, p99 = [], []
        for _ in range(repeats):
            clock = FakeClock()
            controller = Controller(model, ik, clock=clock)
            controller.run_ticks(5)
            controller.set_mode("robotic")
            tcp = np.asarray(controller.state.tcp_commanded_ft)
            times = []
            for k in range(6):
                controller.set_target(tcp + np.array([2.0 * (-1) ** k, 1.0, -1.5 * (k % 2)]))
                for _ in range(150):
                    clock.advance(0.02)
                    began = time.perf_counter()
                    controller.step()
                    times.append((time.perf_counter() - began) * 1000)
            p50.append(float(np.median(times)))
            p99.append(float(np.percentile(times, 99)))
        out[name] = {"tick_ms_p50": _summary(p50), "tick_ms_p99": _summary(p99)}
    out["world_over_empty_p50"] = round(
        out["world"]["tick_ms_p50"]["median"] / out["empty"]["tick_ms_p50"]["median"], 2
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--skip-training", action="store_true")
    parser.add_argument(
        "--quick", action="store_true", help="a smaller sweep section (the suite's smoke run)"
    )
    args = parser.parse_args()
    result: dict[str, Any] = {
        "benchmark": "world",
        "command": "python bench/world.py"
        + (" --skip-training" if args.skip_training else "")
        + (" --quick" if args.quick else ""),
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_1min": round(os.getloadavg()[0], 2),
        },
        "repeats": args.repeats,
        "clearance": clearance_speed(args.repeats),
        "planning": planning(args.repeats),
        "ticks": ticks(args.repeats),
        "sweep": sweep(args.quick),
    }
    if not args.skip_training:
        result["training"] = training()
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
