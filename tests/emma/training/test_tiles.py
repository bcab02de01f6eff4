"""Tiled training: the plan, one table whatever the backend, the edges as smooth as inside,
and workers that die, runs that are cancelled (local process pool and a real Ray cluster)."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest

from emma import default_model
from emma.errors import CancelledError, ConfigurationError
from emma.tables.grid import annulus_grid, plane_grid
from emma.training.backends import LocalBackend, RayBackend, make_backend
from emma.training.tiles import edge_smoothness, plan_steps, plan_tiles, train_tiled
from emma.training.trainer import TrainerSettings, TrainingProgress, train

MODEL = default_model()
FAST = TrainerSettings(solve_passes=6, coevolution_passes=12, reachability_restarts=1)
GRID = annulus_grid((15.0, 36.0), (1.0, 29.0), 5.0, model=MODEL)  # 804 nodes, 18 tiles
TILE_NODES = 100


def _same(a, b) -> None:
    assert np.array_equal(a.q10, b.q10)
    assert np.array_equal(a.reached, b.reached)
    assert np.array_equal(a.reason, b.reason)


def _tiled(**options):
    """The test grid tiled with the fast settings, seed 3 unless `options` say otherwise."""
    return train_tiled(
        MODEL, GRID, **{"settings": FAST, "seed": 3, "tile_nodes": TILE_NODES, **options}
    )


@pytest.fixture(scope="module")
def inline_table():
    return _tiled()


def test_the_plan_is_the_grids_and_no_two_tiles_of_a_wave_share_a_face() -> None:
    tiling = plan_tiles(GRID, TILE_NODES)
    assert len(tiling.tiles) > 8 and tiling.waves > 2
    by_block = {t.block: t for t in tiling.tiles}
    for tile in tiling.tiles:
        for axis in range(3):
            for step in (-1, 1):
                block = list(tile.block)
                block[axis] += step
                other = by_block.get(tuple(block))
                if other is not None:
                    assert abs(other.wave - tile.wave) == 1
                    assert (other.number in tile.halo_from) == (other.wave < tile.wave)
    # Every inside node in exactly one tile.
    owner = np.zeros(GRID.shape, dtype=int)
    for t in tiling.tiles:
        owner[tuple(slice(a, b) for a, b in zip(t.start, t.stop, strict=True))] += 1
    assert (owner[GRID.inside] == 1).all()
    steps = plan_steps(tiling)
    assert len(steps) == 2 * len(tiling.tiles)
    assert plan_tiles(GRID, TILE_NODES).tiles == tiling.tiles  # the grid's, nothing else


@pytest.mark.parametrize("bad", [0, 63, 10**7, 2.5, True, "100"])
def test_a_bad_tile_size_is_refused_saying_what_is_allowed(bad) -> None:
    with pytest.raises(ConfigurationError, match="tile_nodes must be a whole number in 64"):
        plan_tiles(GRID, bad)


@pytest.mark.parametrize(
    ("kind", "options", "message"),
    [
        ("gpu", {}, "backend must be one of inline, local, ray"),
        ("local", {"workers": 0}, "workers must be a whole number in 1 .. 1024"),
        ("local", {"address": "auto"}, "an address is for the ray backend only"),
        ("ray", {"address": "nowhere"}, "a Ray address is 'auto'"),
    ],
)
def test_a_bad_backend_is_refused_saying_what_is_allowed(kind, options, message) -> None:
    with pytest.raises(ConfigurationError, match=message):
        make_backend(kind, **options)


def test_a_plane_grid_of_several_tiles_trains_one_legal_table() -> None:
    # The plane's nodes are (x, 0, z) points of a 2-D grid: the plan orders its tiles by
    # the grid's own coordinates (`emma train --spacing 0.5` once failed here).
    grid = plane_grid((15.0, 36.0), (1.0, 29.0), 2.0, name="coarse")
    tiling = plan_tiles(grid, 64)
    assert len(tiling.tiles) > 1 and tiling.waves > 1
    table = train_tiled(MODEL, grid, settings=FAST, seed=5, tile_nodes=64)
    assert table.q10.shape == (*grid.shape, 10)
    assert table.reached.mean() > 0.5
    assert np.nanmax(table.error_ft[table.reached]) <= FAST.tolerance_ft


def test_a_grid_of_one_tile_trains_exactly_as_the_untiled_trainer() -> None:
    grid = plane_grid((15.0, 36.0), (1.0, 29.0), 3.0, name="coarse")
    assert len(plan_tiles(grid).tiles) == 1
    _same(
        train_tiled(MODEL, grid, settings=FAST, seed=5), train(MODEL, grid, settings=FAST, seed=5)
    )


def test_the_local_pool_gives_the_inline_table_bit_for_bit(inline_table) -> None:
    steps: list[TrainingProgress] = []
    table = _tiled(backend=LocalBackend(2), progress=steps.append)
    _same(table, inline_table)
    assert table.meta["tiling"]["backend"] == {"kind": "local", "workers": 2}
    assert [s.tiles_done for s in steps] == list(range(1, len(steps) + 1))
    assert steps[-1].tiles_done == steps[-1].tiles_total
    assert steps[-1].nodes_done == GRID.n_inside
    assert steps[-1].nodes_reached == int(table.reached.sum())


def test_another_seed_gives_another_table(inline_table) -> None:
    other = _tiled(seed=4)
    assert not np.array_equal(other.q10, inline_table.q10)


def test_the_edges_of_the_tiles_are_as_smooth_as_their_insides(inline_table) -> None:
    stats = edge_smoothness(inline_table, TILE_NODES)
    edge, inside = stats["edge"], stats["interior"]
    assert edge["pairs"] > 200 and inside["pairs"] > 200
    assert edge["median"] <= 1.25 * inside["median"]
    assert edge["p95"] <= 1.25 * inside["p95"]
    assert edge["over_10_share"] <= inside["over_10_share"] + 0.01
    # And the tiled table is legal and exact where it says it is reached.
    assert np.nanmax(inline_table.error_ft[inline_table.reached]) <= FAST.tolerance_ft


def _kill_one(pids, killed: list[int]) -> None:
    for pid in pids():
        if pid not in killed:
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
            return


def test_a_local_worker_killed_mid_run_has_its_tiles_retried(inline_table) -> None:
    backend = LocalBackend(2)
    killed: list[int] = []

    def progress(update: TrainingProgress) -> None:
        if update.tiles_done == 3 and not killed:
            _kill_one(backend.worker_pids, killed)

    table = _tiled(backend=backend, progress=progress)
    assert killed
    _same(table, inline_table)


def test_a_cancelled_local_run_stops_its_workers() -> None:
    backend = LocalBackend(2)
    seen: list[list[int]] = []
    with pytest.raises(CancelledError, match="training cancelled"):
        _tiled(
            seed=0,
            backend=backend,
            progress=lambda update: seen.append(backend.worker_pids()),
            cancel=lambda: len(seen) >= 2,
        )
    assert seen[-1]
    assert all(_gone(pid) for pid in seen[-1])


def _gone(pid: int, timeout_s: float = 10.0) -> bool:
    """Whether process `pid` (a child of ours, or not) ends within `timeout_s`."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)  # reap it, if it is our child
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


# ------------------------------------------------------------------ a real Ray cluster


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def _ray_tile_pids() -> list[int]:
    """Ray worker processes running a tile now (Ray titles them after the task)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if b"ray::_ray_tile" in (entry / "cmdline").read_bytes():
                    pids.append(int(entry.name))
            except OSError:
                continue
    return pids


def test_ray_gives_the_inline_table_bit_for_bit(ray_cluster, inline_table) -> None:
    steps: list[TrainingProgress] = []
    table = _tiled(backend=RayBackend(2), progress=steps.append)
    _same(table, inline_table)
    assert steps[-1].tiles_done == steps[-1].tiles_total == 2 * len(plan_tiles(GRID, 150).tiles)
    assert table.meta["tiling"]["workers_seen"] >= 1


def test_a_ray_worker_killed_mid_run_has_its_tiles_retried(ray_cluster, inline_table) -> None:
    killed: list[int] = []

    def progress(update: TrainingProgress) -> None:
        if not killed and update.tiles_done >= 2:
            _kill_one(_ray_tile_pids, killed)

    table = _tiled(backend=RayBackend(2), progress=progress)
    assert killed, "no Ray worker was running a tile to kill"
    assert table.meta["tiling"]["retried_tiles"] >= 1
    _same(table, inline_table)


def test_a_cancelled_ray_run_stops_its_tasks(ray_cluster) -> None:
    cancel = threading.Event()
    with pytest.raises(CancelledError, match="training cancelled"):
        _tiled(
            seed=0,
            backend=RayBackend(2),
            progress=lambda update: cancel.set() if update.tiles_done >= 2 else None,
            cancel=cancel.is_set,
        )
    import time

    deadline = time.monotonic() + 20.0
    while _ray_tile_pids() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _ray_tile_pids()


def test_a_tile_none_of_whose_nodes_was_reached_has_nothing_to_co_evolve() -> None:
    from emma.training.profiles import get_profile
    from emma.training.tile import Step, TileTask, train_tile
    from emma.training.tiles import _Assembly

    tiling = plan_tiles(GRID, TILE_NODES)
    assembly = _Assembly(tiling)  # nothing reached yet: stage 2 finds no node of its own
    task = assembly.task(Step(2, 0), MODEL, get_profile("default"), FAST, 0)
    assert isinstance(task, TileTask) and not task.own.any()
    result = train_tile(MODEL, task)
    assert not result.reached.any() and result.fk_evaluations == 0
    before = assembly.q10.copy()
    assembly.take(Step(2, 0), result)
    assert np.array_equal(assembly.q10, before) and not assembly.reached.any()


def test_the_station_and_the_trainer_never_import_ray() -> None:
    import subprocess
    import sys

    code = (
        "import sys, app.cli, app.station, app.jobs, emma.training.tiles, emma.training.backends; "
        "emma.training.backends.make_backend('ray'); "
        "assert 'ray' not in sys.modules, 'ray imported'"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
