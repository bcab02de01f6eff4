"""Tiled training: a grid cut into tiles that train in parallel and meet through halos.

`train_tiled(model, grid, backend=...)` returns the same `Table` as
`emma.training.trainer.train` would, trained tile by tile:

- `plan_tiles` cuts the grid's index space into blocks of about `tile_nodes` nodes (a
  property of the grid, never of the workers). The tiles that hold nodes form a graph by
  shared faces; breadth-first from the tile that holds the grid's middle node, it falls
  into *waves*. That graph is bipartite (two tiles that share a face differ by one in one
  block coordinate), so no two tiles of a wave share a face.
- A tile of wave 0 trains on its own (walk seeding from an anchor). A tile of a later wave
  trains against a *halo*: the reached nodes of its face neighbours of earlier waves, one
  layer deep, given and held fixed. Its seeding grows from that halo by continuation
  (`WarmStart.grow`), so the tile lies on its neighbours' branch of solutions, and its
  co-evolution counts the pairs across the tile's edge as it counts the pairs inside, with
  the halo side fixed. Every pair of neighbouring nodes in two tiles is thus smoothed by
  the later tile's co-evolution.
- A tile may start once every tile in its halo is done (a task graph, not a barrier per
  wave); its seed comes from the run's seed and its number. So a tile's inputs are fixed
  by the plan, whatever ran where: the same seed gives the same table bit for bit on one
  worker or many, in this process or on a cluster. A grid of one tile trains exactly as
  `train` does.

One tile's work is `emma.training.tile.train_tile`; backends (`emma.training.backends`)
run it: ``inline`` (this process), ``local`` (a process pool over the machine's cores, the
default) and ``ray`` (a Ray cluster). A tile whose worker dies is run again; the job still
succeeds.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import N_POSITIONING
from emma.errors import CancelledError, ConfigurationError
from emma.tables.grid import Grid
from emma.tables.table import Reason, Table, model_meta, neighbour_penalty
from emma.training.profiles import Profile
from emma.training.trainer import (
    CancelCallback,
    ProgressCallback,
    TrainerSettings,
    TrainingProgress,
    checked_inputs,
    train,
)

if TYPE_CHECKING:
    from emma.training.backends import Backend

from emma.training.backends import InlineBackend
from emma.training.tile import Step, TileResult, TileTask

DEFAULT_TILE_NODES = 2000
"""Nodes per tile (of its index box, inside the tank or not): small enough that the waves
of a large grid keep many workers busy, large enough that the halo (one layer of nodes
round a tile, held fixed) is a small share of the work."""
TILE_NODES_RANGE = (64, 200_000)


@dataclass(frozen=True)
class Tile:
    """One tile: its number, block coordinates, index box `[start, stop)` in the grid,
    wave, the tiles whose nodes form its halo (face neighbours of earlier waves), and its
    nodes inside the tank."""

    number: int
    block: tuple[int, ...]
    start: tuple[int, ...]
    stop: tuple[int, ...]
    wave: int
    halo_from: tuple[int, ...]
    n_inside: int


@dataclass(frozen=True)
class Tiling:
    """A grid cut into tiles (see the module's docstring)."""

    grid: Grid
    block_shape: tuple[int, ...]
    tiles: tuple[Tile, ...]

    @property
    def waves(self) -> int:
        return 1 + max((t.wave for t in self.tiles), default=-1)

    def describe(self) -> dict[str, Any]:
        """Plain data for a table's metadata and reports."""
        sizes = [t.n_inside for t in self.tiles]
        per_wave = [sum(1 for t in self.tiles if t.wave == w) for w in range(self.waves)]
        return {
            "tiles": len(self.tiles),
            "block_shape": list(self.block_shape),
            "waves": self.waves,
            "tiles_per_wave": per_wave,
            "nodes_per_tile_max": max(sizes, default=0),
            "nodes_per_tile_median": float(np.median(sizes)) if sizes else 0.0,
        }


def _block_shape(shape: tuple[int, ...], tile_nodes: int) -> tuple[int, ...]:
    """Blocks about `tile_nodes` nodes, as near cubes as the grid's axes allow."""
    side = [1] * len(shape)
    remaining = list(range(len(shape)))
    budget = float(tile_nodes)
    # Axes shorter than the cube side take their whole length; the others share the rest.
    while remaining:
        edge = budget ** (1.0 / len(remaining))
        short = [a for a in remaining if shape[a] <= edge]
        if not short:
            for a in remaining:
                side[a] = max(1, min(shape[a], round(edge)))
            break
        for a in short:
            side[a] = shape[a]
            budget /= shape[a]
            remaining.remove(a)
    return tuple(side)


def plan_tiles(grid: Grid, tile_nodes: int = DEFAULT_TILE_NODES) -> Tiling:
    """Cut `grid` into tiles of about `tile_nodes` nodes and order them into waves."""
    low, high = TILE_NODES_RANGE
    if (
        isinstance(tile_nodes, bool)
        or not isinstance(tile_nodes, int)
        or not (low <= tile_nodes <= high)
    ):
        raise ConfigurationError(
            f"tile_nodes must be a whole number in {low} .. {high}; got {tile_nodes!r}"
        )
    shape = grid.shape
    block = _block_shape(shape, tile_nodes)
    counts = tuple(math.ceil(n / b) for n, b in zip(shape, block, strict=True))
    inside = grid.inside
    occupied: dict[tuple[int, ...], int] = {}
    for key in np.ndindex(*counts):
        box = tuple(
            slice(k * b, min((k + 1) * b, n)) for k, b, n in zip(key, block, shape, strict=True)
        )
        n_inside = int(inside[box].sum())
        if n_inside:
            occupied[key] = n_inside
    if not occupied:
        raise ConfigurationError("the grid has no node inside the tank; nothing to train")
    wave = _waves(grid, block, occupied)
    order = sorted(occupied, key=lambda k: (wave[k], k))
    number = {key: i for i, key in enumerate(order)}
    tiles = []
    for key in order:
        faces = [nb for nb in _face_neighbours(key) if nb in occupied and wave[nb] < wave[key]]
        tiles.append(
            Tile(
                number=number[key],
                block=tuple(int(k) for k in key),
                start=tuple(k * b for k, b in zip(key, block, strict=True)),
                stop=tuple(min((k + 1) * b, n) for k, b, n in zip(key, block, shape, strict=True)),
                wave=wave[key],
                halo_from=tuple(sorted(number[nb] for nb in faces)),
                n_inside=occupied[key],
            )
        )
    return Tiling(grid, block, tuple(tiles))


def _face_neighbours(key: tuple[int, ...]) -> Iterator[tuple[int, ...]]:
    for axis in range(len(key)):
        for step in (-1, 1):
            yield tuple(k + step if a == axis else k for a, k in enumerate(key))


def _waves(
    grid: Grid, block: tuple[int, ...], occupied: dict[tuple[int, ...], int]
) -> dict[tuple[int, ...], int]:
    """Breadth-first wave of every occupied block over shared faces, from the block of the
    inside node nearest the middle of the inside nodes; a part of the grid the first search
    does not reach starts its own, from its block nearest that middle, in later waves."""
    nodes = grid.coordinates.reshape(-1, grid.ndim)  # a plane grid's (x, z), a volume's xyz
    flat = np.flatnonzero(grid.inside.reshape(-1))
    points = nodes[flat]
    middle = np.median(points, axis=0)
    by_distance = np.argsort(np.linalg.norm(points - middle, axis=1), kind="stable")
    index = np.array(np.unravel_index(flat[by_distance], grid.shape)).T
    ranked = [tuple(int(v) for v in i // np.array(block)) for i in index]
    wave: dict[tuple[int, ...], int] = {}
    next_wave = 0
    for seed in ranked:
        if seed in wave:
            continue
        wave[seed] = next_wave
        queue = deque([seed])
        while queue:
            key = queue.popleft()
            for nb in _face_neighbours(key):
                if nb in occupied and nb not in wave:
                    wave[nb] = wave[key] + 1
                    queue.append(nb)
        next_wave = max(wave.values()) + 1
        if len(wave) == len(occupied):
            break
    return wave


def tile_seed(seed: int, number: int, n_tiles: int) -> int:
    """The seed of tile `number`: the run's seed for a grid of one tile (which then trains
    exactly as `train` does), else drawn from the run's seed and the tile's number."""
    if n_tiles == 1:
        return seed
    return int(np.random.SeedSequence([seed, number]).generate_state(1, dtype=np.uint32)[0])


# ------------------------------------------------------------------ the whole run


@dataclass
class _Assembly:
    """The table so far: every tile's nodes as its steps come back."""

    tiling: Tiling
    q10: np.ndarray = field(init=False)
    reached: np.ndarray = field(init=False)
    error_ft: np.ndarray = field(init=False)
    reason: np.ndarray = field(init=False)
    owner: np.ndarray = field(init=False)
    done: set[Step] = field(default_factory=set)
    fk_evaluations: int = 0
    counters: dict[str, int] = field(default_factory=dict)
    step_seconds: dict[Step, float] = field(default_factory=dict)
    step_bytes: dict[Step, tuple[int, int]] = field(default_factory=dict)
    workers: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        shape = self.tiling.grid.shape
        self.q10 = np.zeros((*shape, N_POSITIONING))
        self.reached = np.zeros(shape, dtype=bool)
        self.error_ft = np.full(shape, np.nan)
        self.reason = np.full(shape, Reason.OUTSIDE_TANK, dtype=np.int8)
        self.owner = np.full(shape, -1, dtype=np.int64)
        for t in self.tiling.tiles:
            self.owner[_box(t)] = t.number

    def crop(self, tile: Tile) -> tuple[tuple[slice, ...], tuple[slice, ...]]:
        """The tile's sub-grid box (its box and one layer round it) in the grid, and the
        tile's own box within that sub-grid."""
        shape = self.tiling.grid.shape
        outer = tuple(
            slice(max(a - 1, 0), min(b + 1, n))
            for a, b, n in zip(tile.start, tile.stop, shape, strict=True)
        )
        own = tuple(
            slice(a - o.start, b - o.start)
            for a, b, o in zip(tile.start, tile.stop, outer, strict=True)
        )
        return outer, own

    def task(
        self, step: Step, model: Model, profile: Profile, settings: TrainerSettings, seed: int
    ) -> TileTask:
        """The work of one step. Stage 1: the tile's nodes, with the reached face layer of
        its earlier-wave neighbours as the halo. Stage 2: its reached nodes, with the reached
        face layer of every neighbour as the halo, each node in its tile's region."""
        tile = self.tiling.tiles[step.number]
        grid = self.tiling.grid
        outer, own_box = self.crop(tile)
        axes = tuple(a[s] for a, s in zip(grid.axes, outer, strict=True))
        sub = Grid(grid.kind, axes, grid.inside[outer], grid.name)
        own = np.zeros(sub.shape, dtype=bool)
        own[own_box] = True
        own &= sub.inside
        face = np.zeros(sub.shape, dtype=bool)
        for axis in range(sub.ndim):
            for shift in (-1, 1):
                face |= np.roll(own, shift, axis=axis) & ~_rolled_edge(sub.shape, axis, shift)
        owner = self.owner[outer]
        sources = tile.halo_from if step.stage == 1 else tuple(range(len(self.tiling.tiles)))
        halo = face & ~own & self.reached[outer] & np.isin(owner, sources)
        n_tiles = len(self.tiling.tiles)
        region = None
        if step.stage == 2:
            own &= self.reached[outer]
            region = np.where(own | halo, owner, -1)
        given = own | halo if step.stage == 2 else halo
        task = TileTask(
            number=tile.number,
            grid=sub,
            own=own,
            halo=halo,
            halo_q10=np.where(given[..., None], self.q10[outer], 0.0),
            seed=tile_seed(seed, tile.number + (step.stage - 1) * n_tiles, n_tiles),
            profile=profile,
            settings=settings,
            region=region,
        )
        self.step_bytes[step] = (_nbytes(task), 0)
        return task

    def take(self, step: Step, result: TileResult) -> None:
        tile = self.tiling.tiles[step.number]
        _, own_box = self.crop(tile)
        box = _box(tile)
        mine = self.tiling.grid.inside[box]
        if step.stage == 2:  # only the nodes it co-evolved (the reached ones)
            mine = mine & self.reached[box]
        for target, source in (
            (self.q10, result.q10),
            (self.reached, result.reached),
            (self.error_ft, result.error_ft),
            (self.reason, result.reason),
        ):
            part = target[box]
            part[mine] = source[own_box][mine]
        self.done.add(step)
        self.fk_evaluations += result.fk_evaluations
        for key, value in result.counters.items():
            self.counters[key] = self.counters.get(key, 0) + value
        self.step_seconds[step] = result.seconds
        self.step_bytes[step] = (self.step_bytes.get(step, (0, 0))[0], _nbytes(result))
        if result.worker:
            self.workers.add(result.worker)


def _nbytes(item: TileTask | TileResult) -> int:
    """The array bytes a task or result carries between processes (its halo traffic)."""
    arrays = [v for v in vars(item).values() if isinstance(v, np.ndarray)]
    if isinstance(item, TileTask):
        arrays += [*item.grid.axes, item.grid.inside]
    return sum(a.nbytes for a in arrays)


def _box(tile: Tile) -> tuple[slice, ...]:
    return tuple(slice(a, b) for a, b in zip(tile.start, tile.stop, strict=True))


def _rolled_edge(shape: tuple[int, ...], axis: int, shift: int) -> np.ndarray:
    """Where `np.roll(_, shift, axis)` wrapped round (to be masked off)."""
    edge = np.zeros(shape, dtype=bool)
    index = [slice(None)] * len(shape)
    index[axis] = slice(0, 1) if shift > 0 else slice(shape[axis] - 1, shape[axis])
    edge[tuple(index)] = True
    return edge


def plan_steps(tiling: Tiling) -> dict[Step, tuple[Step, ...]]:
    """Every step and the steps whose results it reads (see `_Assembly.task`). Stage 2 of
    an even-wave tile follows stage 1 of it and of its neighbours; of an odd-wave tile,
    stage 2 of its neighbours (all even: no two tiles that share a face run stage 2 at
    once, and each reads fixed inputs). A grid of one tile has stage 1 only."""
    faces: dict[int, list[int]] = {t.number: [] for t in tiling.tiles}
    index = {t.block: t.number for t in tiling.tiles}
    for t in tiling.tiles:
        faces[t.number] = [index[b] for b in _face_neighbours(t.block) if b in index]
    steps: dict[Step, tuple[Step, ...]] = {}
    for t in tiling.tiles:
        steps[Step(1, t.number)] = tuple(Step(1, n) for n in t.halo_from)
    if len(tiling.tiles) > 1:
        for t in tiling.tiles:
            if t.wave % 2 == 0:
                after = [Step(1, t.number), *(Step(1, n) for n in faces[t.number])]
            else:
                after = [Step(1, t.number), *(Step(2, n) for n in faces[t.number])]
            steps[Step(2, t.number)] = tuple(after)
    return steps


def train_tiled(
    model: Model,
    grid: Grid,
    *,
    profile: str | Profile = "default",
    settings: TrainerSettings | None = None,
    seed: int = 0,
    backend: Backend | None = None,
    tile_nodes: int = DEFAULT_TILE_NODES,
    progress: ProgressCallback | None = None,
    cancel: CancelCallback | None = None,
) -> Table:
    """Train an IK table for `grid` tile by tile on `backend` (default: inline, in this
    process; `emma.training.backends.make_backend` builds the others). The table does not depend
    on the backend or its workers (see the module's docstring).

    progress: called as each step of a tile is done (phase "tiles"). cancel: polled while
    tiles run; when it returns True, the running tiles are stopped and `CancelledError` is
    raised.
    """
    chosen, chosen_settings = checked_inputs(grid, profile, settings, seed)
    tiling = plan_tiles(grid, tile_nodes)
    steps = plan_steps(tiling)
    runner = backend or InlineBackend()
    if len(steps) == 1:
        # A grid of one tile has nothing to spread: it trains here, as `train` does (with
        # its progress pass by pass).
        return train(
            model,
            grid,
            profile=chosen,
            settings=chosen_settings,
            seed=seed,
            progress=progress,
            cancel=cancel,
        )
    started = time.perf_counter()
    assembly = _Assembly(tiling)
    waiting = set(steps)

    def ready() -> list[Step]:
        return sorted(s for s in waiting if all(a in assembly.done for a in steps[s]))

    retries = runner.run(
        model,
        ready=ready,
        task=lambda step: assembly.task(step, model, chosen, chosen_settings, seed),
        take=lambda step, result: _taken(assembly, step, result, len(steps), started, progress),
        cancel=cancel,
        start=waiting.discard,
    )
    if len(assembly.done) != len(steps):  # pragma: no cover - the backends ensure it
        raise CancelledError("training stopped before every tile was trained")
    return _table(model, chosen, chosen_settings, seed, assembly, runner, retries, started)


def _taken(
    assembly: _Assembly,
    step: Step,
    result: TileResult,
    n_steps: int,
    started: float,
    progress: ProgressCallback | None,
) -> None:
    assembly.take(step, result)
    if progress is None:
        return
    grid = assembly.tiling.grid
    inside = grid.inside
    finite = assembly.error_ft[inside & np.isfinite(assembly.error_ft)]
    done_nodes = sum(
        assembly.tiling.tiles[s.number].n_inside for s in assembly.done if s.stage == 1
    )
    progress(
        TrainingProgress(
            pass_number=len(assembly.done),
            phase="tiles",
            nodes_reached=int(assembly.reached.sum()),
            nodes_total=grid.n_inside,
            best_distance_ft=float(finite.min()) if finite.size else math.inf,
            mean_distance_ft=float(finite.mean()) if finite.size else math.inf,
            penalty_mean_rad=0.0,
            max_step_deg=0.0,
            fk_evaluations=assembly.fk_evaluations,
            elapsed_s=time.perf_counter() - started,
            tiles_done=len(assembly.done),
            tiles_total=n_steps,
            nodes_done=done_nodes,
        )
    )


def _table(
    model: Model,
    profile: Profile,
    settings: TrainerSettings,
    seed: int,
    assembly: _Assembly,
    backend: Backend,
    retries: int,
    started: float,
) -> Table:
    from dataclasses import replace

    grid = assembly.tiling.grid
    reached = assembly.reached & grid.inside
    duration = time.perf_counter() - started
    meta = {
        **model_meta(model),
        "profile": profile.to_dict(),
        "settings": settings.to_dict(),
        "seed": seed,
        "tolerance_ft": settings.tolerance_ft,
        "duration_s": duration,
        "fk_evaluations": assembly.fk_evaluations,
        "counters": dict(assembly.counters),
        "tiling": {
            **assembly.tiling.describe(),
            "backend": backend.describe(),
            "retried_tiles": retries,
            "steps": len(assembly.done),
            "step_seconds_sum": sum(assembly.step_seconds.values()),
            # Per step: [stage, tile, seconds, bytes sent, bytes returned] (bench/scale.py).
            "step_costs": [
                [s.stage, s.number, round(assembly.step_seconds[s], 4), *assembly.step_bytes[s]]
                for s in sorted(assembly.done)
            ],
            "workers_seen": len(assembly.workers),
        },
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    table = Table(
        grid=grid,
        q10=assembly.q10,
        reached=reached,
        error_ft=assembly.error_ft,
        penalty=neighbour_penalty(grid, assembly.q10, reached),
        reason=assembly.reason,
        meta=meta,
    )
    return replace(table, meta={**meta, "stats": table.stats()})


def edge_pairs(tiling: Tiling) -> np.ndarray:
    """`(P,)` bool over `tiling.grid.neighbour_pairs`: whether a pair of neighbouring
    nodes lies in two tiles (across a tile's edge) rather than inside one."""
    grid = tiling.grid
    owner = np.full(grid.shape, -1, dtype=np.int64)
    for t in tiling.tiles:
        owner[tuple(slice(a, b) for a, b in zip(t.start, t.stop, strict=True))] = t.number
    flat = owner.reshape(-1)
    pairs = grid.neighbour_pairs
    return flat[pairs[:, 0]] != flat[pairs[:, 1]]


def pair_steps_deg(table: Table) -> tuple[np.ndarray, np.ndarray]:
    """Every pair of neighbouring reached nodes (`grid.neighbour_pairs` rows) and its
    largest joint step (deg, mast excluded)."""
    pairs = table.grid.neighbour_pairs
    reached = table.reached.reshape(-1)
    keep = reached[pairs[:, 0]] & reached[pairs[:, 1]]
    q = table.q10.reshape(-1, N_POSITIONING)
    step = np.degrees(np.abs(q[pairs[:, 0]] - q[pairs[:, 1]])[:, 1:].max(axis=1))
    return np.flatnonzero(keep), step[keep]


def edge_smoothness(table: Table, tile_nodes: int = DEFAULT_TILE_NODES) -> dict[str, Any]:
    """Neighbour step statistics (deg) of pairs across tile edges and of pairs inside
    tiles, for the tiling a table of this grid is trained on."""
    tiling = plan_tiles(table.grid, tile_nodes)
    rows, step = pair_steps_deg(table)
    across = edge_pairs(tiling)[rows]

    def stats(values: np.ndarray) -> dict[str, float]:
        if values.size == 0:
            return {
                "pairs": 0,
                "median": 0.0,
                "mean": 0.0,
                "p95": 0.0,
                "p99": 0.0,
                "over_10_share": 0.0,
            }
        return {
            "pairs": int(values.size),
            "median": float(np.median(values)),
            "mean": float(values.mean()),
            "p95": float(np.percentile(values, 95)),
            "p99": float(np.percentile(values, 99)),
            "over_10_share": float((values > 10.0).mean()),
        }

    return {"edge": stats(step[across]), "interior": stats(step[~across])}
