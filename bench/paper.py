"""The paper's method run as long as the paper ran it: its co-evolution strategies, with
their curves, next to our default schedule.

On the default grid (the plane x 15..36 ft, z 1..29 ft at 1 ft, 638 nodes), in one run:

- the independent starting table: the paper's distance passes (`TrainerSettings.preset
  ("paper")`: neighbour seeding, no polish, no reachability proof, up to 200 passes)
  with no co-evolution;
- from that same table, each of the paper's strategies for up to `--passes` passes (1 000)
  or until it stalls (`coevolution_stall_passes`, `--stall` 50: that many passes in a row
  that neither lower the mean penalty by 0.1 % nor reach another node): (a)
  `penalty_strict` (the penalty drops, the distance does not worsen), (b)
  `penalty_relaxed` (the penalty drops, the node stays within the relaxed distance,
  2 in), (c) `both` (the penalty and the fitness both improve), and `alternating` (a
  relaxed penalty pass, then a distance pass);
- our default schedule from scratch (walk seeding, polish, reachability proof, smoothing).

For every pass of each: nodes within 1 inch, the mean and largest neighbour step (deg, the
largest per-joint difference to a neighbour, mast excluded), the paper's penalty (its
equation (1): a node's summed joint-space distances to its reached neighbours, mean over
reached nodes, rad) and FK evaluations. Writes bench/results/paper.json (and, with
`--plot`, bench/results/paper.png: the curves against passes and against FK evaluations)
and prints the JSON.

    python bench/paper.py [--passes 1000] [--stall 50] [--seed 0] [--plot] [--replot]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from emma import default_model  # noqa: E402
from emma.arm.model import Model  # noqa: E402
from emma.tables.grid import default_plane_grid  # noqa: E402
from emma.tables.table import Table, neighbour_penalty  # noqa: E402
from emma.training.trainer import Coevolution, TrainerSettings, TrainingProgress, WarmStart, train  # noqa: E402

RESULTS = ROOT / "bench" / "results"
STRATEGIES: tuple[Coevolution, ...] = ("penalty_strict", "penalty_relaxed", "both", "alternating")
LABELS = {
    "independent": "independent start (paper's distance passes)",
    "penalty_strict": "(a) penalty, distance not worse",
    "penalty_relaxed": "(b) penalty, distance relaxed to 2 in",
    "both": "(c) penalty and fitness both improve",
    "alternating": "alternating (b) and distance passes",
    "default": "our default schedule",
}


class Curve:
    """The progress of one run, pass by pass (`TrainingProgress`), from an offset of FK
    evaluations (a strategy's curve starts where the independent table's ends)."""

    def __init__(self, fk_offset: int = 0) -> None:
        self.fk_offset = fk_offset
        self.points: list[dict[str, Any]] = []

    def __call__(self, update: TrainingProgress) -> None:
        self.points.append(
            {
                "pass": update.pass_number,
                "phase": update.phase,
                "nodes_within_1in": update.nodes_reached,
                "penalty_mean_rad": round(update.penalty_mean_rad, 5),
                "step_mean_deg": round(update.mean_step_deg, 3),
                "step_max_deg": round(update.max_step_deg, 2),
                "fk_evaluations": self.fk_offset + update.fk_evaluations,
            }
        )


def figures(table: Table, seconds: float, curve: Curve) -> dict[str, Any]:
    """The finished table's figures; the penalty is the paper's (equation (1))."""
    stats = table.stats()
    reached = np.asarray(table.reached)
    penalty = neighbour_penalty(table.grid, table.q10, reached)[reached]
    return {
        "seconds": round(seconds, 2),
        "passes": len(curve.points),
        "fk_evaluations": curve.points[-1]["fk_evaluations"] if curve.points else 0,
        "nodes_within_1in": int(stats["n_reached"]),
        "nodes_inside": int(stats["n_inside"]),
        "tcp_error_max_in": round(float(stats["tcp_error_max_in"]), 3),
        "step_mean_deg": round(float(stats["neighbour_step_mean_deg"]), 2),
        "step_max_deg": round(float(stats["neighbour_step_max_deg"]), 1),
        "penalty_mean_rad": round(float(penalty.mean()) if penalty.size else 0.0, 4),
    }


def run(
    model: Model, settings: TrainerSettings, seed: int, *, start: Table | None, fk_offset: int = 0
) -> tuple[Table, dict[str, Any], Curve]:
    grid = default_plane_grid()
    curve = Curve(fk_offset)
    warm = None
    if start is not None:
        everything = np.ones(grid.shape, dtype=bool)
        warm = WarmStart(start.q10, everything, ~everything)
    began = time.perf_counter()
    table = train(model, grid, settings=settings, seed=seed, progress=curve, warm_start=warm)
    return table, figures(table, time.perf_counter() - began, curve), curve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--passes", type=int, default=1000)
    parser.add_argument("--stall", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plot", action="store_true", help="also bench/results/paper.png")
    parser.add_argument("--out", type=Path, default=RESULTS / "paper.json")
    parser.add_argument(
        "--replot", action="store_true", help="only redraw the plot from the JSON of --out"
    )
    args = parser.parse_args()
    if args.replot:
        plot(json.loads(args.out.read_text())["runs"], args.out.with_suffix(".png"))
        return
    model = default_model()
    paper = TrainerSettings.preset("paper")
    start, start_figures, start_curve = run(
        model, replace(paper, coevolution="none"), args.seed, start=None
    )
    runs: dict[str, Any] = {"independent": {**start_figures, "curve": start_curve.points}}
    offset = start_figures["fk_evaluations"]
    for strategy in STRATEGIES:
        # One distance pass on the nodes not yet within the paper's 1/4 in, then the strategy.
        settings = replace(
            paper,
            solve_passes=1,
            coevolution=strategy,
            coevolution_passes=args.passes,
            coevolution_stall_passes=args.stall,
        )
        _, result, curve = run(model, settings, args.seed, start=start, fk_offset=offset)
        runs[strategy] = {**result, "curve": curve.points}
    _, result, curve = run(model, TrainerSettings(), args.seed, start=None)
    runs["default"] = {**result, "curve": curve.points}
    out = {
        "benchmark": "paper",
        "command": "python bench/paper.py" + (" --plot" if args.plot else ""),
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
        "grid": "default plane: x 15..36 ft, z 1..29 ft, 1 ft (638 nodes)",
        "seed": args.seed,
        "passes_at_most": args.passes,
        "stall_passes": args.stall,
        "relaxed_distance_in": round(paper.relaxed_distance_ft * 12, 2),
        "runs": runs,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    if args.plot:
        plot(runs, args.out.with_suffix(".png"))
    print(
        json.dumps(
            {k: {f: v for f, v in r.items() if f != "curve"} for k, r in runs.items()}, indent=2
        )
    )


def plot(runs: dict[str, Any], path: Path) -> None:
    """The curves: nodes within 1 in, mean and largest step, the paper's penalty, each
    against passes (top) and against FK evaluations (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = (
        ("nodes_within_1in", "nodes within 1 in"),
        ("step_mean_deg", "mean neighbour step (deg)"),
        ("step_max_deg", "largest neighbour step (deg)"),
        ("penalty_mean_rad", "paper's penalty, eq. (1) (rad)"),
    )
    figure, axes = plt.subplots(2, 4, figsize=(18, 8))
    for row, x in enumerate(("pass", "fk_evaluations")):
        for ax, (key, title) in zip(axes[row], metrics, strict=True):
            for name, result in runs.items():
                points = result["curve"]
                ax.plot([p[x] for p in points], [p[key] for p in points], label=LABELS[name])
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("passes" if x == "pass" else "FK evaluations")
            if x == "fk_evaluations":
                ax.set_xscale("log")
            if key != "nodes_within_1in":
                ax.set_yscale("log")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    figure.suptitle("The paper's co-evolution strategies from one independent table, and ours")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


if __name__ == "__main__":
    main()
