"""The controller: tick time in robotic mode, reaching random targets, limits used.

Prints one JSON object:

- `tick_ms`: computing time of one tick (`Controller.step`: request, limiter, plant, state)
  in robotic mode while the target moves every tick (a vertical 3 ft circle, one turn per
  10 s, re-planned on every update): p50 and p99 per repeat and their medians across
  repeats (the machine may be shared: the median of the repeats is the figure);
  `replan_ms` the same for `set_target` (the re-plan runs in the caller's thread);
  `static_tick_ms` while following one path, `teleop_tick_ms` while slewing in teleop.
  Goal: p99 under 2 ms at 50 Hz (90 % of the period free).
- `targets`: 20 random reachable targets (any azimuth) one after the other from rest: time
  to arrive (simulated seconds) and TCP path length (ft) each, their totals, planned path
  lengths, the largest distance of the TCP from the planned path and the final error
  (inches); `arrived` those within 0.01 inch of their target, `given_up` the reasons of
  paths the controller gave up (the table IK misses the path somewhere: it stops short);
  `refused` counts targets refused at once because the path passes where the table IK is
  off by more than its tolerance (drawn again).
- `limits`: the largest |velocity| and |acceleration| of any joint over every tick as a
  fraction of its limit (commanded and measured), the largest TCP speed (ft/s).

Time is a FakeClock: ticks run back to back, the motion is the same on every machine and
only the computing times vary.

    python bench/controller.py [--table tables/default.npz] [--targets 20] [--repeats 3]

Without --table it uses tables/default.npz, or trains a coarse table (3 ft grid) in this
run when there is none (and says so).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from emma import TableIK, default_model, load_table
from emma.arm.model import Model
from emma.control.clock import FakeClock
from emma.control.controller import Controller, ControllerState, OutOfWorkspaceError
from emma.tables.table import Table

INCH = 1.0 / 12.0
DEFAULT_TABLE = Path(__file__).resolve().parents[1] / "tables" / "default.npz"
GOAL_P99_MS = 2.0


def load(path: Path | None, model: Model) -> tuple[Table, str]:
    if path is not None:
        return load_table(path, model), str(path)
    if DEFAULT_TABLE.exists():
        return load_table(DEFAULT_TABLE, model), "tables/default.npz"
    from emma.tables.grid import plane_grid
    from emma.training.trainer import train

    table = train(model, plane_grid((15.0, 36.0), (1.0, 29.0), 3.0), seed=0)
    return table, "trained in this run (3 ft grid; no tables/default.npz)"


def percentiles_ms(seconds: list[float]) -> dict[str, float]:
    values = np.array(seconds) * 1e3
    return {
        "p50": round(float(np.percentile(values, 50)), 3),
        "p99": round(float(np.percentile(values, 99)), 3),
    }


def medians(runs: list[dict[str, float]]) -> dict[str, Any]:
    return {
        "median_p50": round(statistics.median(r["p50"] for r in runs), 3),
        "median_p99": round(statistics.median(r["p99"] for r in runs), 3),
        "repeats": runs,
    }


def random_target(ik: TableIK, rng: np.random.Generator) -> np.ndarray:
    """A random world target (ft) that the table IK reaches: (r, z) in the reached nodes'
    extent, any azimuth."""
    nodes = ik.table.grid.nodes[ik.table.reached]
    r_lo, r_hi = nodes[:, 0].min(), nodes[:, 0].max()
    z_lo, z_hi = nodes[:, 2].min(), nodes[:, 2].max()
    while True:
        r, z = rng.uniform(r_lo, r_hi), rng.uniform(z_lo, z_hi)
        phi = rng.uniform(-math.pi, math.pi)
        point = np.array([r * math.cos(phi), r * math.sin(phi), z])
        if bool(ik.solve(point).ok):
            return point


def moving_target(ik: TableIK, model: Model, ticks: int) -> tuple[list[float], list[float], int]:
    """Tick and re-plan times (s) while the target circles (3 ft radius) every tick, and
    how many of the updates the controller refused."""
    c = Controller(model, ik, clock=FakeClock())
    c.set_mode("robotic")
    # A vertical circle at azimuth 30 deg, clear of the floor and the walls.
    radial = np.array([math.cos(math.radians(30.0)), math.sin(math.radians(30.0)), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    centre = 27.0 * radial + 18.0 * up
    first = centre + 3.0 * radial
    c.set_target(first)
    while c.state.path_ft is not None or c.state.tick == 0 or c.state.dq_commanded.any():
        c.run_ticks(1)  # get onto the circle first
    ticks_s, replans_s, refused = [], [], 0
    for i in range(ticks):
        angle = 2.0 * math.pi * i / 500.0  # one turn per 10 s: the TCP keeps up
        target = centre + 3.0 * (math.cos(angle) * radial + math.sin(angle) * up)
        started = time.perf_counter()
        try:
            c.set_target(target)
        except OutOfWorkspaceError:
            refused += 1  # the arm goes on to the last target it took
        replans_s.append(time.perf_counter() - started)
        ticks_s.append(c.run_ticks(1).tick_duration_s)
    return ticks_s, replans_s, refused


def static_and_teleop(ik: TableIK, model: Model, ticks: int) -> tuple[list[float], list[float]]:
    """Tick times (s) following one long path, and slewing in teleop."""
    c = Controller(model, ik, clock=FakeClock())
    c.set_mode("robotic")
    c.set_target([33.0, 8.0, 5.0])
    static = [c.run_ticks(1).tick_duration_s for _ in range(ticks)]
    c.set_mode("teleop")
    targets = c.state.q11_commanded.copy()
    targets[0] += math.radians(60.0)
    targets[8] -= math.radians(120.0)
    c.set_joint_targets(targets)
    teleop = [c.run_ticks(1).tick_duration_s for _ in range(ticks)]
    return static, teleop


def off_path_ft(path: Any, points: np.ndarray) -> float:
    """Largest distance (ft) of `points` `(N, 3)` from the path's geometry: to the nearest
    of its segments between dense samples (one per 0.01 ft)."""
    n = max(2, math.ceil(path.length_ft / 0.01) + 1)
    dense = path.point_at(np.linspace(0.0, path.length_ft, n))
    a, b = dense[:-1], dense[1:]
    ab = b - a
    worst = 0.0
    for p in points:
        t = np.clip(
            np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-30),
            0.0,
            1.0,
        )
        worst = max(worst, float(np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1))))
    return worst


def reach_targets(ik: TableIK, model: Model, count: int, seed: int) -> dict[str, Any]:
    """Drive to `count` random targets in turn from rest; times, lengths, path fidelity,
    limits used. Targets the controller refuses (a path through cells where the table IK
    is off by more than its tolerance) are counted and replaced."""
    rng = np.random.default_rng(seed)
    c = Controller(model, ik, clock=FakeClock())
    c.set_mode("robotic")
    states: list[ControllerState] = [c.state]
    each: list[dict[str, Any]] = []
    refused = 0
    while len(each) < count:
        target = random_target(ik, rng)
        try:
            c.set_target(target)
        except OutOfWorkspaceError:
            refused += 1
            continue
        path = c._follower.path  # type: ignore[union-attr]
        mine: list[ControllerState] = []
        for _ in range(round(600.0 * c.rate_hz)):
            mine.append(c.run_ticks(1))
            if c.state.path_ft is None and not c.state.dq_commanded.any():
                break
        tcp = np.array([states[-1].tcp_commanded_ft] + [s.tcp_commanded_ft for s in mine])
        measured = np.array([s.tcp_ft for s in mine])
        each.append(
            {
                "time_s": round(len(mine) * c.dt, 2),
                "tcp_path_ft": round(
                    float(np.sum(np.linalg.norm(np.diff(tcp, axis=0), axis=1))), 3
                ),
                "planned_ft": round(float(path.length_ft), 3),
                "off_path_in": round(off_path_ft(path, tcp[::4]) / INCH, 4),
                "measured_off_path_in": round(off_path_ft(path, measured[::4]) / INCH, 4),
                "final_error_in": float(np.linalg.norm(mine[-1].tcp_commanded_ft - target) / INCH),
                "arrived": bool(np.linalg.norm(mine[-1].tcp_commanded_ft - target) < 0.01 * INCH),
                "given_up": mine[-1].rejected,
                "off_path_ticks": sum(
                    1 for s in mine if any("off the path" in w for w in s.limits)
                ),
            }
        )
        states += mine
    q = np.array([s.q_commanded for s in states])
    qm = np.array([s.q_measured for s in states])
    v_lim, a_lim = np.asarray(model.velocity_limits), np.asarray(model.acceleration_limits)

    def fractions(angles: np.ndarray) -> tuple[float, float]:
        v = np.diff(angles, axis=0) / c.dt
        a = np.diff(v, axis=0) / c.dt
        return float(np.max(np.abs(v) / v_lim)), float(np.max(np.abs(a) / a_lim))

    v_cmd, a_cmd = fractions(q)
    v_meas, a_meas = fractions(qm)
    tcp = np.array([s.tcp_commanded_ft for s in states])
    arrived = [e for e in each if e["arrived"]]
    return {
        "count": len(each),
        "arrived": len(arrived),
        "given_up": [e["given_up"] for e in each if e["given_up"]],
        "refused": refused,
        "arrived_time_s": round(sum(e["time_s"] for e in arrived), 2),
        "arrived_tcp_path_ft": round(sum(e["tcp_path_ft"] for e in arrived), 3),
        "max_final_error_arrived_in": max((e["final_error_in"] for e in arrived), default=None),
        "total_time_s": round(sum(e["time_s"] for e in each), 2),
        "total_tcp_path_ft": round(sum(e["tcp_path_ft"] for e in each), 3),
        "total_planned_ft": round(sum(e["planned_ft"] for e in each), 3),
        "max_off_path_in": max(e["off_path_in"] for e in each),
        "max_measured_off_path_in": max(e["measured_off_path_in"] for e in each),
        "max_final_error_in": max(e["final_error_in"] for e in each),
        "off_path_ticks": sum(e["off_path_ticks"] for e in each),
        "each": each,
        "limits": {
            "velocity_fraction_commanded": round(v_cmd, 6),
            "acceleration_fraction_commanded": round(a_cmd, 6),
            "velocity_fraction_measured": round(v_meas, 6),
            "acceleration_fraction_measured": round(a_meas, 6),
            "tcp_speed_max_ft_s": round(
                float(np.max(np.linalg.norm(np.diff(tcp, axis=0), axis=1)) / c.dt), 6
            ),
        },
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--table", type=Path, default=None)
    parser.add_argument("--targets", type=int, default=20)
    parser.add_argument("--ticks", type=int, default=1500, help="ticks per timing repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    model = default_model()
    table, source = load(args.table, model)
    ik = TableIK(model, table)
    moving_target(ik, model, 50)  # compile and warm up outside the timing

    tick_runs, replan_runs, static_runs, teleop_runs = [], [], [], []
    refused_updates = 0
    for _ in range(args.repeats):
        ticks_s, replans_s, refused_updates = moving_target(ik, model, args.ticks)
        tick_runs.append(percentiles_ms(ticks_s))
        replan_runs.append(percentiles_ms(replans_s))
        static_s, teleop_s = static_and_teleop(ik, model, args.ticks // 2)
        static_runs.append(percentiles_ms(static_s))
        teleop_runs.append(percentiles_ms(teleop_s))
    tick = medians(tick_runs)
    reached = reach_targets(ik, model, args.targets, args.seed)
    result = {
        "benchmark": "controller",
        "table": source,
        "rate_hz": 50.0,
        "tick_ms": {
            **tick,
            "goal_p99": GOAL_P99_MS,
            "meets_goal": tick["median_p99"] < GOAL_P99_MS,
        },
        "replan_ms": medians(replan_runs),
        "moving_target_refused_updates": refused_updates,
        "static_tick_ms": medians(static_runs),
        "teleop_tick_ms": medians(teleop_runs),
        "targets": {k: v for k, v in reached.items() if k != "limits"},
        "limits": reached["limits"],
        "clock": "FakeClock: ticks back to back; computing times are machine time",
        "wall_s": round(time.perf_counter() - started, 1),
    }
    json.dump(result, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
