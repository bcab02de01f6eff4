"""Per-sector plane tables against the 3-D (volume) table where the contents break the
tank's symmetry: which kind should the station train for a world?

Prints one JSON object and writes it to bench/results/sectors.json (`--out`). In one run,
on the example world (worlds/example-tank.toml: five pipes and trees, a scanned waste
surface):

- volume: the ring r 15..36 ft, z 1..29 ft at 2 ft (`emma.tables.grid.annulus_grid`), trained
  from scratch in this process (the committed tables/example-tank.npz is compared with it);
- sectors, for each K of `--sectors`: the mast angle split into K sectors of equal width,
  each served by its own plane table (x 15..36 ft, z 1..29 ft at `--spacing`; x runs on to
  the next node past 36 ft: 37 ft at 2 ft), its mast carried to the target's azimuth
  within the sector. A sector's plane is trained against the contents the arm meets at
  `--samples` mast angles spread over the sector: the world turned so that the sector's
  centre lies at mast angle 0, one copy of every object per sampled angle, the waste the
  highest of the turned surfaces (resampled on its own grid). Every reached node is then
  checked in the true world at those angles (its configuration turned by the mast, its
  target's margin from the contents): one that is illegal at any of them is dropped. The
  IK of a sector is `emma.ik.table_ik.TableIK` on its plane with the true world's model (the
  table's model fields relabelled to it: the plane's joints other than the mast do not
  depend on the angle), so the contents are checked at the target's own azimuth, as the
  station would.

For each: training time (all K planes together) and nodes; coverage: the share of
`--targets` targets drawn uniformly in the ring (every azimuth, inside the tank and clear
of the contents by the TCP margin, `emma.tables.grid.inside_tank`) answered with a legal
configuration within 1 inch (the IK's answer checked again by `model.is_legal` and the
FK), also over the targets at r 16..35 ft alone, away from the ring's edges where a grid's
outer cells lose corners; continuity: the largest joint change (deg, any joint) between
answers to targets 0.1 ft apart (pairs across the mast's end stop at azimuth 180 deg
counted apart), and, for the sectors, between the two planes' answers to one target on a
sector boundary (a jump the TCP does not move for); memory: the table arrays and the
table files. For scale, the arm's own reach over the same targets: one plane table of the
empty tank, checked in the empty tank.

    python bench/sectors.py [--sectors 12,24,36,72] [--targets 20000] [--seed 0]
        [--spacing 2] [--samples 5] [--out bench/results/sectors.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from emma import default_model  # noqa: E402
from emma.arm.model import Model  # noqa: E402
from emma.arm.spec import N_JOINTS  # noqa: E402
from emma.arm.tank import Cylinder, Obstacle, WasteSurface  # noqa: E402
from emma.ik.table_ik import TableIK  # noqa: E402
from emma.tables.grid import annulus_grid, inside_tank, plane_grid  # noqa: E402
from emma.tables.table import Reason, Table, load_table, model_meta, neighbour_penalty, save_table  # noqa: E402
from emma.training.trainer import train  # noqa: E402
from emma.world.file import World, load_world  # noqa: E402

WORLD = ROOT / "worlds" / "example-tank.toml"
TABLE = ROOT / "tables" / "example-tank.npz"
OUT = ROOT / "bench" / "results" / "sectors.json"
R_FT = (15.0, 36.0)
Z_FT = (1.0, 29.0)
INNER_R_FT = (16.0, 35.0)
"""Radii away from the ring's edges, where a grid's outer cells lose corners."""
TOLERANCE_FT = 1.0 / 12.0
STEP_FT = 0.1
"""Distance between the two targets of a continuity pair."""
PAIRS = 3000
CROSSINGS = 600
"""Continuity pairs drawn (the ones both answered count) and boundary targets drawn."""


# ------------------------------------------------------------------ geometry


def _turn(points: Any, angle: float) -> np.ndarray:
    """Points `(..., 3)` turned by `angle` (rad) about the tank's axis."""
    p = np.asarray(points, dtype=np.float64)
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1], p[..., 2]], -1)


def _turned(obstacle: Obstacle, angle: float, name: str) -> Obstacle:
    if isinstance(obstacle, Cylinder):
        start, end = _turn(obstacle.start_ft, angle), _turn(obstacle.end_ft, angle)
        return replace(obstacle, name=name, start_ft=tuple(start), end_ft=tuple(end))
    centre = _turn(obstacle.center_ft, angle)
    return replace(
        obstacle, name=name, center_ft=tuple(centre), yaw_deg=obstacle.yaw_deg + math.degrees(angle)
    )


def _turned_waste(waste: WasteSurface, angles: np.ndarray) -> WasteSurface:
    """The highest of the surfaces turned by each of `angles`, on the waste's own grid."""
    ny, nx = waste.shape
    x = waste.origin_ft[0] + waste.spacing_ft * np.arange(nx)
    y = waste.origin_ft[1] + waste.spacing_ft * np.arange(ny)
    grid = np.stack([*np.meshgrid(x, y), np.zeros((ny, nx))], axis=-1)
    heights = np.zeros((ny, nx))
    for angle in angles:
        seen = _turn(grid, -angle)  # where the surface point now above the node came from
        heights = np.maximum(heights, waste.height_at(seen[..., 0], seen[..., 1]))
    return WasteSurface(waste.origin_ft, waste.spacing_ft, heights, source="sector")


def sector_world(world: World, angles: np.ndarray) -> World:
    """What a plane at mast angle 0 meets if it must be legal at every mast angle in
    `angles`: the contents turned by minus each angle, one copy per angle."""
    objects = tuple(
        _turned(o, -a, f"{o.name}.{k}") for k, a in enumerate(angles) for o in world.objects
    )
    waste = None if world.waste is None else _turned_waste(world.waste, -np.asarray(angles))
    return replace(world, objects=objects, waste=waste)


def plane_x_range(spacing: float) -> tuple[float, float]:
    """The planes' x axis: from 15 ft to the first node at or beyond 36 ft, so that a plane
    spans the ring's radii (15..36 ft at 2 ft would stop at 35 ft)."""
    count = math.ceil((R_FT[1] - R_FT[0]) / spacing - 1e-9)
    return (R_FT[0], R_FT[0] + count * spacing)


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)


# ------------------------------------------------------------------ tables


def sector_table(
    world: World, model: Model, centre: float, offsets: np.ndarray, spacing: float
) -> tuple[Table, int]:
    """The plane table of the sector round `centre` (rad), for `model` (the true world),
    and the number of reached nodes dropped by the check in the true world."""
    seen = sector_world(world, centre + offsets).model()
    name = f"sector {math.degrees(centre):g}"
    grid = plane_grid(plane_x_range(spacing), Z_FT, spacing, model=seen, name=name)
    table = train(seen, grid, seed=0)
    index = np.flatnonzero(table.reached.reshape(-1))
    q = table.q.reshape(-1, N_JOINTS)[index].copy()
    nodes = grid.nodes.reshape(-1, 3)[index]
    good = np.ones(index.size, dtype=bool)
    for offset in offsets:
        angle = _wrap(centre + offset)
        q[:, 0] = angle
        good &= model.is_legal(q) & inside_tank(model, _turn(nodes, angle))
    reached = table.reached.reshape(-1).copy()
    reason = table.reason.reshape(-1).copy()
    reached[index[~good]] = False
    reason[index[~good]] = Reason.TANK_CLEARANCE
    reached = reached.reshape(grid.shape)
    meta = {
        **table.meta,
        **model_meta(model),
        "sector": {"centre_deg": math.degrees(centre), "offsets_deg": np.degrees(offsets).tolist()},
    }
    checked = Table(
        grid=grid,
        q10=table.q10,
        reached=reached,
        error_ft=table.error_ft,
        penalty=neighbour_penalty(grid, table.q10, reached),
        reason=reason.reshape(grid.shape),
        meta=meta,
    )
    return replace(checked, meta={**meta, "stats": checked.stats()}), int((~good).sum())


def footprint(tables: list[Table]) -> dict[str, int]:
    """Bytes of the tables' arrays in memory and of their files."""
    arrays = sum(
        t.q10.nbytes + t.reached.nbytes + t.error_ft.nbytes + t.penalty.nbytes + t.reason.nbytes
        for t in tables
    )
    with tempfile.TemporaryDirectory() as folder:
        files = sum(
            save_table(t, Path(folder) / f"{k}.npz").stat().st_size for k, t in enumerate(tables)
        )
    return {"array_bytes": int(arrays), "file_bytes": int(files)}


# ------------------------------------------------------------------ answers


class Sectors:
    """IK from K sector planes: each target is answered by the plane of its sector."""

    def __init__(self, model: Model, tables: list[Table]) -> None:
        self.iks = [TableIK(model, t) for t in tables]
        self.width = 2.0 * math.pi / len(tables)

    def sector_of(self, points: np.ndarray) -> np.ndarray:
        """Sector index `(N,)`: sector k spans centre k * width -/+ half a width."""
        phi = np.arctan2(points[:, 1], points[:, 0])
        return np.floor(phi / self.width + 0.5).astype(np.int64) % len(self.iks)

    def solve_in(self, which: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q `(N, 20)` and the IK's reason `(N,)` ("" when ok) from sector `which` `(N,)`."""
        q = np.zeros((len(points), N_JOINTS))
        reason = np.empty(len(points), dtype=object)
        for k in np.unique(which):
            mine = which == k
            result = self.iks[k].solve(points[mine])
            q[mine], reason[mine] = result.q, result.reason
        return q, reason

    def solve(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.solve_in(self.sector_of(points), points)


class OneTable:
    """IK from one table, answering like `Sectors.solve`."""

    def __init__(self, model: Model, table: Table) -> None:
        self.ik = TableIK(model, table)

    def solve(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        result = self.ik.solve(points)
        return result.q, result.reason


def _good(model: Model, points: np.ndarray, q: np.ndarray, reason: np.ndarray) -> np.ndarray:
    """Where the IK's answer is ok, and legal within 1 inch by the model's own checks."""
    error = np.linalg.norm(model.tcp(q) - points, axis=-1)
    return (reason == "") & model.is_legal(q) & (error <= TOLERANCE_FT)


def answered(model: Model, solver: Any, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q `(N, 20)` and whether each target got a good answer (`_good`)."""
    q, reason = solver.solve(points)
    return q, _good(model, points, q, reason)


# ------------------------------------------------------------------ measures


def ring_targets(model: Model, n: int, rng: np.random.Generator) -> np.ndarray:
    """n targets uniform in the ring's volume, inside the tank and clear of the contents."""
    kept: list[np.ndarray] = []
    while sum(len(k) for k in kept) < n:
        m = 2 * n
        r = np.sqrt(rng.uniform(R_FT[0] ** 2, R_FT[1] ** 2, m))
        phi = rng.uniform(-math.pi, math.pi, m)
        points = np.stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(*Z_FT, m)], axis=-1)
        kept.append(points[inside_tank(model, points)])
    return np.concatenate(kept)[:n]


def coverage(model: Model, solver: Any, targets: np.ndarray) -> dict[str, Any]:
    """The share of `targets` with a good answer (all, and at `INNER_R_FT`), the IK's
    reasons for the others, and the IK's time per target."""
    started = time.perf_counter()
    q, reason = solver.solve(targets)
    seconds = time.perf_counter() - started
    good = _good(model, targets, q, reason)
    radius = np.hypot(targets[:, 0], targets[:, 1])
    inner = (radius >= INNER_R_FT[0]) & (radius <= INNER_R_FT[1])
    missed = {str(r): int((reason == r).sum()) for r in np.unique(reason[reason != ""])}
    return {
        "targets": len(targets),
        "answered": int(good.sum()),
        "share": round(float(good.mean()), 4),
        "share_r16_35": round(float(good[inner].mean()), 4),
        "missed_by_reason": missed,
        "ik_ok_but_check_fails": int(((reason == "") & ~good).sum()),
        "solve_us_per_target": round(seconds / len(targets) * 1e6, 2),
    }


def _steps_deg(q_a: np.ndarray, q_b: np.ndarray) -> dict[str, Any]:
    """The largest joint change of each pair (deg): quantiles, and how many pass 5, 10 deg."""
    step = np.degrees(np.abs(q_a - q_b).max(axis=-1))
    if step.size == 0:
        return {"pairs": 0}
    return {
        "pairs": int(step.size),
        "median_deg": round(float(np.median(step)), 3),
        "p95_deg": round(float(np.percentile(step, 95)), 3),
        "p99_deg": round(float(np.percentile(step, 99)), 3),
        "max_deg": round(float(step.max()), 2),
        "over_5_deg": int((step > 5.0).sum()),
        "over_10_deg": int((step > 10.0).sum()),
    }


def neighbour_steps(
    model: Model, solver: Any, targets: np.ndarray, rng: np.random.Generator
) -> dict[str, Any]:
    """Joint changes between answers to targets `STEP_FT` apart (both answered; for
    sectors, both in one sector). Pairs on either side of azimuth 180 deg are counted
    apart: there the mast (-180 .. 180 deg) turns a whole turn whatever the table."""
    a = targets[rng.choice(len(targets), PAIRS, replace=False)]
    direction = rng.normal(size=a.shape)
    b = a + STEP_FT * direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    q_a, good_a = answered(model, solver, a)
    q_b, good_b = answered(model, solver, b)
    both = good_a & good_b
    if isinstance(solver, Sectors):
        both &= solver.sector_of(a) == solver.sector_of(b)
    end_stop = (a[:, 0] < 0) & (b[:, 0] < 0) & (np.sign(a[:, 1]) != np.sign(b[:, 1]))
    kept = both & ~end_stop
    return {
        **_steps_deg(q_a[kept], q_b[kept]),
        "across_mast_end_stop": int((both & end_stop).sum()),
    }


def boundary_jumps(model: Model, sectors: Sectors, rng: np.random.Generator) -> dict[str, Any]:
    """Joint changes between the two neighbouring planes' answers to one target on the
    boundary of their sectors (both answered)."""
    k = rng.integers(len(sectors.iks), size=CROSSINGS)
    phi = (k + 0.5) * sectors.width
    r = np.sqrt(rng.uniform(R_FT[0] ** 2, R_FT[1] ** 2, CROSSINGS))
    points = np.stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(*Z_FT, CROSSINGS)], -1)
    keep = inside_tank(model, points)
    points, k = points[keep], k[keep]
    q_a, reason_a = sectors.solve_in(k, points)
    q_b, reason_b = sectors.solve_in((k + 1) % len(sectors.iks), points)
    both = _good(model, points, q_a, reason_a) & _good(model, points, q_b, reason_b)
    return {"targets": len(points), **_steps_deg(q_a[both], q_b[both])}


def _counts(tables: list[Table]) -> dict[str, int]:
    """Nodes inside the tank and reached, over `tables`."""
    return {
        "nodes_inside": sum(t.grid.n_inside for t in tables),
        "nodes_reached": sum(int(t.reached.sum()) for t in tables),
    }


def volume(model: Model, targets: np.ndarray, rng: np.random.Generator) -> dict[str, Any]:
    """The world's volume table trained here, compared with the committed one, and measured."""
    grid = annulus_grid(R_FT, Z_FT, 2.0, model=model, name="example-tank")
    started = time.perf_counter()
    table = train(model, grid, seed=0)
    seconds = time.perf_counter() - started
    committed = load_table(TABLE, model)
    solver = OneTable(model, table)
    return {
        "spacing_ft": 2.0,
        "train_s": round(seconds, 1),
        **_counts([table]),
        "illegal_nodes": int((~model.is_legal(table.q[table.reached])).sum()),
        "committed_nodes_reached": int(committed.reached.sum()),
        "same_as_committed": bool(np.array_equal(committed.q10, table.q10)),
        "coverage": coverage(model, solver, targets),
        "neighbour_steps": neighbour_steps(model, solver, targets, rng),
        "memory": {**footprint([table]), "committed_file_bytes": TABLE.stat().st_size},
    }


def reach_without_contents(targets: np.ndarray, spacing: float) -> dict[str, Any]:
    """The arm's own reach over the same targets, for scale: one plane table of the empty
    tank, its answers checked in the empty tank (no contents to keep clear of)."""
    empty = default_model()
    grid = plane_grid(plane_x_range(spacing), Z_FT, spacing, model=empty, name="empty")
    started = time.perf_counter()
    table = train(empty, grid, seed=0)
    seconds = time.perf_counter() - started
    return {
        "spacing_ft": spacing,
        "plane_x_ft": list(plane_x_range(spacing)),
        "train_s": round(seconds, 1),
        **_counts([table]),
        "coverage": coverage(empty, OneTable(empty, table), targets),
    }


def sectors(
    world: World,
    model: Model,
    k: int,
    spacing: float,
    samples: int,
    targets: np.ndarray,
    rng: np.random.Generator,
) -> dict[str, Any]:
    """K sector planes (sector s centred at mast angle s * 360 / K deg), trained and measured."""
    width = 2.0 * math.pi / k
    offsets = np.linspace(-width / 2, width / 2, samples)
    tables, dropped, seconds = [], 0, []
    for s in range(k):
        started = time.perf_counter()
        table, lost = sector_table(world, model, _wrap(s * width), offsets, spacing)
        seconds.append(time.perf_counter() - started)
        tables.append(table)
        dropped += lost
    solver = Sectors(model, tables)
    return {
        "sectors": k,
        "width_deg": round(math.degrees(width), 3),
        "spacing_ft": spacing,
        "plane_x_ft": list(plane_x_range(spacing)),
        "samples_per_sector": samples,
        "train_s": round(sum(seconds), 1),
        "train_s_per_plane_median": round(float(np.median(seconds)), 2),
        **_counts(tables),
        "dropped_by_true_world_check": dropped,
        "coverage": coverage(model, solver, targets),
        "neighbour_steps": neighbour_steps(model, solver, targets, rng),
        "boundary_jumps": boundary_jumps(model, solver, rng),
        "memory": footprint(tables),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sectors", default="12,24,36,72", help="values of K, comma-separated")
    parser.add_argument("--targets", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--spacing", type=float, default=2.0, help="plane grid spacing (ft)")
    parser.add_argument("--samples", type=int, default=5, help="mast angles checked per sector")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    counts = [int(v) for v in args.sectors.split(",")]
    world = load_world(WORLD)
    model = world.model()
    rng = np.random.default_rng(args.seed)
    targets = ring_targets(model, args.targets, rng)
    started = time.perf_counter()
    result: dict[str, Any] = {
        "benchmark": "sectors",
        "command": " ".join(["python bench/sectors.py", *sys.argv[1:]]),
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_1min": round(os.getloadavg()[0], 2),
        },
        "world": world.name,
        "seed": args.seed,
        "volume": volume(model, targets, rng),
        "empty_tank_plane": reach_without_contents(targets, args.spacing),
        "sectors": [
            sectors(world, model, k, args.spacing, args.samples, targets, rng) for k in counts
        ],
    }
    result["wall_s"] = round(time.perf_counter() - started, 1)
    text = json.dumps(result, indent=2)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text + "\n", encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
