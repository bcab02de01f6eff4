"""Fingerprints of what EMMA answers, to show that a change of layout changed no answer.

    python bench/fingerprint.py > new.json
    git worktree add /tmp/before <commit>
    PYTHONPATH=/tmp/before python bench/fingerprint.py > old.json
    diff old.json new.json       # nothing: every answer the same, bit for bit

Each entry is a SHA-256 of the raw bytes of a deterministic answer on fixed inputs: forward
kinematics and Jacobians, clearance, the table IK (refined and raw, inside, beyond the
trained cells and out of reach), a planned path and its timing, a sweep over the example
world's waste, a controller driven through teleop, robotic targets, a sweep and an e-stop
on a fake clock (every published state), and a small table trained from scratch (inline
and tiled). It runs against the code on `sys.path` (PYTHONPATH), through the import paths
of before and after the layout of issue 27.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if os.environ.get("PYTHONPATH") is None:
    sys.path.insert(0, str(ROOT))

import emma  # noqa: E402
from emma import Controller, FakeClock, TableIK, default_model, load_table  # noqa: E402


def _first(*paths: str) -> Any:
    """The first importable of `module:name` paths (the layout before or after issue 27)."""
    import importlib

    for path in paths:
        module, name = path.split(":")
        try:
            return getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError):
            continue
    raise ImportError(f"none of {paths}")


plane_grid = _first("emma.tables.grid:plane_grid", "emma.grid:plane_grid")
train = _first("emma.training.trainer:train", "emma.trainer:train")
TrainerSettings = _first("emma.training.trainer:TrainerSettings", "emma.trainer:TrainerSettings")
train_tiled = _first("emma.training.tiles:train_tiled", "emma.tiles:train_tiled")
plan_path = _first("emma.motion.paths:plan_path", "emma.paths:plan_path")
time_scale = _first("emma.motion.paths:time_scale", "emma.paths:time_scale")
plan_sweep = _first("emma.motion.sweep:plan_sweep", "emma.sweep:plan_sweep")
load_world = _first("emma.world.file:load_world", "emma.world:load_world")


def digest(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        if a is None:
            h.update(b"None")
        elif isinstance(a, str | bool | int | float):
            h.update(repr(a).encode())
        else:
            array = np.ascontiguousarray(np.asarray(a))
            h.update(str(array.dtype).encode() + str(array.shape).encode() + array.tobytes())
    return h.hexdigest()


def state_digest(states: list[Any]) -> str:
    """Every field of every state but the tick's measured computing time, and `drive` (what
    the drives said: added by issue 28, so that a state before and after it compare)."""
    skip = {"tick_duration_s", "worst_tick_s", "drive"}
    parts: list[Any] = []
    for state in states:
        for name in sorted(vars(state)):
            if name in skip:
                continue
            value = getattr(state, name)
            parts.append(name)
            parts.append(repr(value) if not isinstance(value, np.ndarray) else value)
    return digest(*parts)


def fingerprints(quick: bool) -> dict[str, str]:
    model = default_model()
    rng = np.random.default_rng(27)
    out: dict[str, str] = {}

    def entry(name: str, make: Callable[[], str]) -> None:
        started = time.perf_counter()
        out[name] = make()
        print(f"{name}: {time.perf_counter() - started:.1f} s", file=sys.stderr)

    q11 = rng.uniform(model.independent_lower, model.independent_upper, (2000, 11))
    q = model.expand(q11)
    entry("fk", lambda: digest(model.chain_points(q), model.tcp(q), model.jacobian(q)))
    entry(
        "clearance",
        lambda: digest(*dataclasses.astuple(model.clearance(q)), model.is_legal(q)),
    )

    table = load_table(ROOT / "tables" / "default.npz", model)
    ik = TableIK(model, table)
    points = np.column_stack(
        [rng.uniform(2, 40, 3000), rng.uniform(-2, 2, 3000), rng.uniform(0, 30, 3000)]
    )
    for refine in (True, False):
        entry(
            f"ik_refine_{refine}",
            lambda refine=refine: digest(
                *(
                    getattr(r, f)
                    for r in [ik.solve(points, refine=refine)]
                    for f in ("q", "error_ft", "ok", "reason", "extrapolated", "nearest_ft")
                )
            ),
        )
    entry("ik_single", lambda: digest(*(ik.solve(p).q for p in points[:200])))
    start = model.expand(np.radians([0, 15, 25, 35, 25, 0, 20, 0, 0, 0, 10]))
    path = plan_path(ik, start, np.array([30.0, 5.0, 8.0]))
    s = np.linspace(0.0, path.length_ft, 101)
    entry("path", lambda: digest(path.point_at(s), path.q_at(s), path.knots))
    entry("timing", lambda: digest(time_scale(path, model).duration_s))

    world = load_world(ROOT / "worlds" / "example-tank.toml")
    wm = world.model()
    wik = TableIK(wm, load_table(ROOT / "tables" / "example-tank.npz", wm))
    sweep = plan_sweep(wik, (22, 30, -6, 6), spacing_ft=1.0, standoff_ft=2.5)
    entry(
        "sweep",
        lambda: digest(sweep.points_ft, sweep.coverage, sweep.duration_s, sweep.line_of_point),
    )

    def drive() -> str:
        c = Controller(model, ik, clock=FakeClock())
        states = []
        c.set_mode("teleop")
        c.set_joint_targets(np.radians([10, 20, 30, 40, 20, 5, 15, 5, 10, 10, 20]))
        states += [c.run_ticks(1) for _ in range(150)]
        c.jog({"mast_roll": 0.2})
        states += [c.run_ticks(1) for _ in range(40)]
        c.set_mode("robotic")
        states += [c.run_ticks(1) for _ in range(100)]
        c.set_target([30.0, 5.0, 8.0])
        states += [c.run_ticks(1) for _ in range(400)]
        c.set_target([20.0, -3.0, 15.0])
        states += [c.run_ticks(1) for _ in range(60)]
        c.estop("fingerprint")
        states += [c.run_ticks(1) for _ in range(200)]
        c.reset()
        states += [c.run_ticks(1) for _ in range(5)]
        return state_digest(states)

    entry("controller", drive)

    def drive_sweep() -> str:
        c = Controller(wm, wik, clock=FakeClock())
        c.set_mode("robotic")
        c.start_sweep(sweep.points_ft)
        states = [c.run_ticks(1) for _ in range(250 if quick else 1500)]
        c.pause_task()
        states += [c.run_ticks(1) for _ in range(100)]
        c.cancel_task()
        states += [c.run_ticks(1) for _ in range(100)]
        return state_digest(states)

    entry("controller_sweep", drive_sweep)

    grid = plane_grid((15.0, 36.0), (1.0, 29.0), 2.0, model=model, name="coarse")
    settings = TrainerSettings(coevolution_passes=20)
    trained = train(model, grid, seed=0, settings=settings)
    entry("train", lambda: digest(trained.q10, trained.reached, trained.reason))
    tiled = train_tiled(model, grid, seed=0, settings=settings, tile_nodes=64)
    entry("train_tiled", lambda: digest(tiled.q10, tiled.reached, tiled.reason))
    print(f"emma from {Path(emma.__file__).resolve().parent}", file=sys.stderr)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a shorter sweep drive")
    args = parser.parse_args()
    print(json.dumps(fingerprints(args.quick), indent=2))


if __name__ == "__main__":
    main()
