"""Training benchmark: the default grid, four ways side by side in one run; prints JSON.

    python bench/train.py              # or: emma bench train
    python bench/train.py --repeats 1 --spacing 3    # a quick look

(a) `default`: our default schedule (walk seeding, ES, polish, reachability, smoothing);
(b) `paper`: the paper's method — (1+1)-ES from random legal starts with neighbour seeding,
    alternating penalty and distance co-evolution — without our additions;
(c) `cma_es`: CMA-ES per node (`cma`), the same fitness, the same FK-evaluation budget per
    node as (a), from the same kind of random legal start;
(d) `least_squares`: scipy least squares per node from random legal restarts, with the
    same legality residuals as our reachability check;
plus `independent`: our schedule without co-evolution (the independently solved table
that the penalty goal compares against).

Every table is checked the same way, by the model's own FK and legality: nodes reached
within 1 inch, TCP error at reached nodes (max, median, inches), and the neighbour penalty
(per node the largest per-joint difference to a reached neighbour, mast excluded, degrees:
mean and max over nodes; and the SPEC penalty, sum of joint-space distances, radians).
The machine is shared, so (a) and (b) run `--repeats` times and report the median wall time;
ratios are against (a) in the same run.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emma import default_model
from emma.arm.model import Model
from emma.arm.spec import N_POSITIONING
from emma.tables.grid import Grid, default_plane_grid, plane_grid
from emma.tables.table import neighbour_penalty, neighbour_step_deg
from emma.training.profiles import Profile, evaluate, expand10, get_profile
from emma.training.reachability import _Problem, _solve
from emma.training.trainer import TrainerSettings, train

TOLERANCE_FT = 1.0 / 12.0
CONVERGED_FT = TrainerSettings().converged_ft
SEED = 0


def measure(model: Model, grid: Grid, q10: np.ndarray, profile: Profile) -> dict[str, Any]:
    """The same checks for every method: independent FK and legality."""
    flat = q10.reshape(-1, N_POSITIONING)
    nodes = grid.nodes.reshape(-1, 3)
    inside = grid.inside.reshape(-1)
    q = expand10(flat)
    error_ft = np.linalg.norm(model.tcp(q) - nodes, axis=1)
    hard_ok = evaluate(model, profile, flat, nodes).hard_ok
    reached = inside & hard_ok & model.is_legal(q) & (error_ft <= TOLERANCE_FT)
    mask = reached.reshape(grid.shape)
    step = neighbour_step_deg(grid, q10, mask)[mask]
    penalty = neighbour_penalty(grid, q10, mask)[mask]
    error_in = error_ft[reached] * 12.0
    return {
        "nodes": int(inside.sum()),
        "nodes_reached": int(reached.sum()),
        "tcp_error_max_in": float(error_in.max()) if error_in.size else math.nan,
        "tcp_error_median_in": float(np.median(error_in)) if error_in.size else math.nan,
        "penalty_step_mean_deg": float(step.mean()) if step.size else math.nan,
        "penalty_step_max_deg": float(step.max()) if step.size else math.nan,
        "penalty_spec_mean_rad": float(penalty.mean()) if penalty.size else math.nan,
        "_reached": reached,
    }


def run_trainer(model: Model, grid: Grid, settings: TrainerSettings) -> tuple[np.ndarray, int]:
    table = train(model, grid, settings=settings, seed=SEED)
    return table.q10, int(table.meta["fk_evaluations"])


def random_legal(
    model: Model, free: np.ndarray, count: int, rng: np.random.Generator
) -> np.ndarray:
    """`count` random legal plane configurations q10 (mast 0), as the trainer draws them."""
    lower = model.independent_lower[:N_POSITIONING]
    upper = model.independent_upper[:N_POSITIONING]
    out = np.zeros((count, N_POSITIONING))
    pending = np.arange(count)
    for _ in range(64):
        draw = rng.uniform(lower, upper, (pending.size, N_POSITIONING)) * free
        ok = model.is_legal(expand10(draw))
        out[pending[ok]] = draw[ok]
        pending = pending[~ok]
        if pending.size == 0:
            break
    out[pending] = draw[~ok]
    return out


def run_cma(
    model: Model, grid: Grid, profile: Profile, budget_per_node: int
) -> tuple[np.ndarray, int]:
    """CMA-ES per node, all nodes asked and told in step, evaluated in one batch."""
    import cma

    rng = np.random.default_rng(SEED)
    free = np.arange(N_POSITIONING) > 0
    lower = model.independent_lower[:N_POSITIONING][free]
    upper = model.independent_upper[:N_POSITIONING][free]
    span = upper - lower
    targets = grid.nodes.reshape(-1, 3)
    n = len(targets)
    starts = random_legal(model, free, n, rng)
    # CMA-ES in coordinates scaled to [0, 1] per joint, so one sigma fits every joint.
    strategies = [
        cma.CMAEvolutionStrategy(
            (starts[i, free] - lower) / span,
            0.2,
            {
                "bounds": [0.0, 1.0],
                "maxfevals": budget_per_node,
                "seed": SEED + i + 1,
                "verbose": -9,
                "tolfun": 1e-13,
                "tolx": 1e-13,
                # Stop a node once as close as our trainer's converged distance.
                "ftarget": CONVERGED_FT,
            },
        )
        for i in range(n)
    ]
    best_q = starts.copy()
    best_f = evaluate(model, profile, starts, targets).fitness
    evaluations = n
    running = list(range(n))
    while running:
        asked = {i: strategies[i].ask() for i in running}
        rows = [(i, k) for i in running for k in range(len(asked[i]))]
        x = np.array([asked[i][k] for i, k in rows])
        q = np.zeros((len(rows), N_POSITIONING))
        q[:, free] = lower + np.clip(x, 0.0, 1.0) * span
        index = np.array([i for i, _ in rows])
        fitness = evaluate(model, profile, q, targets[index]).fitness
        evaluations += len(rows)
        start = 0
        for i in running:
            count = len(asked[i])
            f = fitness[start : start + count]
            strategies[i].tell(asked[i], f.tolist())
            k = int(np.argmin(f))
            if f[k] < best_f[i]:
                best_f[i], best_q[i] = f[k], q[start + k]
            start += count
        running = [i for i in running if not strategies[i].stop()]
    return best_q.reshape(*grid.shape, N_POSITIONING), evaluations


def run_least_squares(
    model: Model, grid: Grid, profile: Profile, restarts: int = 8
) -> tuple[np.ndarray, int]:
    """scipy least squares per node from random legal restarts, legality as residuals."""
    rng = np.random.default_rng(SEED)
    free = np.arange(N_POSITIONING) > 0
    lower = model.independent_lower[:N_POSITIONING][free]
    upper = model.independent_upper[:N_POSITIONING][free]
    targets = grid.nodes.reshape(-1, 3)
    q_out = np.zeros((len(targets), N_POSITIONING))
    evaluations = 0
    for i, target in enumerate(targets):
        problem = _Problem(
            model,
            profile,
            target,
            np.zeros(N_POSITIONING),
            free,
            tank=True,
            self_clearance=True,
            hard_profile=True,
        )
        starts = random_legal(model, free, restarts, rng)[:, free]
        q_out[i], _ = _solve(problem, starts, lower, upper, TOLERANCE_FT, 40)
        evaluations += problem.evaluations
    return q_out.reshape(*grid.shape, N_POSITIONING), evaluations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs of (a) and (b)")
    parser.add_argument("--spacing", type=float, default=1.0, help="grid spacing, ft")
    parser.add_argument("--skip", nargs="*", default=[], help="methods to leave out")
    args = parser.parse_args()
    model = default_model()
    profile = get_profile("default")
    grid = (
        default_plane_grid()
        if args.spacing == 1.0
        else plane_grid((15, 36), (1, 29), args.spacing, name=f"{args.spacing:g}ft")
    )
    results: dict[str, dict[str, Any]] = {}

    def record(name: str, runs: int, method: Any) -> None:
        times, q10, evaluations = [], None, 0
        for _ in range(runs):
            started = time.perf_counter()
            q10, evaluations = method()
            times.append(time.perf_counter() - started)
        assert q10 is not None
        results[name] = {
            "wall_s": statistics.median(times),
            "wall_s_runs": times,
            "fk_evaluations": evaluations,
            **measure(model, grid, q10, profile),
        }
        print(f"bench/train: {name} done in {statistics.median(times):.1f} s", file=sys.stderr)

    record("default", args.repeats, lambda: run_trainer(model, grid, TrainerSettings()))
    budget = max(1, results["default"]["fk_evaluations"] // grid.n_inside)
    peers = {
        "paper": (args.repeats, lambda: run_trainer(model, grid, TrainerSettings.preset("paper"))),
        "cma_es": (1, lambda: run_cma(model, grid, profile, budget)),
        "least_squares": (1, lambda: run_least_squares(model, grid, profile)),
        "independent": (
            1,
            lambda: run_trainer(model, grid, TrainerSettings.preset("independent")),
        ),
    }
    for name, (runs, method) in peers.items():
        if name not in args.skip:
            record(name, runs, method)

    union = np.zeros(grid.size, dtype=bool)
    for result in results.values():
        union |= result["_reached"]
    a = results["default"]
    independent = [
        results[k]["penalty_step_mean_deg"]
        for k in ("cma_es", "least_squares", "independent")
        if k in results
    ]
    for result in results.values():
        reached = result.pop("_reached")
        result["nodes_reached_of_union"] = f"{int(reached.sum())}/{int(union.sum())}"
        result["wall_ratio_to_default"] = result["wall_s"] / a["wall_s"]
        result["fk_ratio_to_default"] = result["fk_evaluations"] / a["fk_evaluations"]
    reached_a = int(a["nodes_reached_of_union"].split("/")[0])
    goals = {
        "reaches_every_node_any_method_reaches": reached_a == int(union.sum()),
        "all_reached_within_1_inch": a["tcp_error_max_in"] <= 1.0,
        "under_60_s": a["wall_s"] < 60.0,
        "neighbour_step_max_at_most_10_deg": a["penalty_step_max_deg"] <= 10.0,
        "mean_step_at_most_half_of_independent": bool(
            independent and a["penalty_step_mean_deg"] <= 0.5 * min(independent)
        ),
    }
    print(
        json.dumps(
            {
                "benchmark": "train",
                "grid": grid.describe(),
                "tolerance_in": TOLERANCE_FT * 12.0,
                "seed": SEED,
                "machine": {
                    "cpus": __import__("os").cpu_count(),
                    "python": platform.python_version(),
                },
                "methods": results,
                "goals_default": goals,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
