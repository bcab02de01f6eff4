"""The suite's order, at the repository's root (in tests/, it would put tests/ on the
import path, whose folders `emma` and `app` would then shadow the packages).

The whole suite runs on every core (at most 4): pytest-xdist, `-n auto --maxprocesses 4
--dist loadgroup` (set in pyproject.toml), one test file to a worker, so that a file's
shared station, browser or trained table starts once. The files that load the machine on
purpose or are judged by a page's liveness (a real Chromium drawing by software, a
CPU-bound neighbour) make one group, run one after the other by one worker: two Chromiums
beside each other on two cores starved a page for over 10 s (its operator lost, in CI).
Before any worker starts, this process compiles numba's kernels and builds the committed
tables' edge layers once, where a fresh clone has neither (`pytest_sessionstart`): left to
the tests, each worker and each station compiled the same kernels side by side, and the
fresh clone's suite took 738 s against 487 s warm. The longest start first: the worker
that drew an 80-second world station last would otherwise run on alone at the end while
the others idle. `pytest -n 0` runs the tests in one process, as before (a single file
or test, for example).
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent

LONGEST_FIRST = (
    "tests/browser/test_ui_browser.py",
    "tests/browser/test_world_browser.py",
    "tests/app/test_world_load.py",
    "tests/browser/test_static_page.py",
    "tests/browser/test_load_browser.py",
    "tests/browser/test_replay_browser.py",
    "tests/browser/test_edge_browser.py",
    "tests/app/control/test_controller_process.py",
    "tests/emma/training/test_tiles.py",
    "tests/bench/test_bench_drive.py",
    "tests/app/drive/test_drive_link.py",
    "tests/app/ui/test_ui_server.py",
    "tests/bench/test_bench_abuse.py",
    "tests/app/control/test_timeouts.py",
    "tests/app/test_serve.py",
    "tests/app/access/test_gate_serve.py",
    "tests/app/door/test_door.py",
    "tests/app/drive/test_serve_drive.py",
    "tests/bench/test_bench_world.py",
    "tests/app/ui/test_ui_replay_gateway.py",
    "tests/app/api/test_api_jobs.py",
    "tests/emma/motion/test_servo.py",
    "tests/bench/test_bench_stop.py",
    "tests/emma/test_architecture.py",
    "tests/app/test_station.py",
    "tests/app/api/test_api_world.py",
    "tests/app/test_cli_train.py",
    "tests/app/api/test_api_access.py",
    "tests/app/test_replays.py",
    "tests/app/api/test_api_servo.py",
    "tests/emma/world/test_world.py",
    "tests/app/recorder/test_recorder.py",
    "tests/emma/arm/test_clearance.py",
    "tests/app/drive/test_drive_security.py",
)
"""Test files by their time here (measured with `--durations=0`, 25 December 2026), the
longest first: the one-at-a-time group's, then every other file of 8 s or more (the files
not named take under 8 s: whichever comes last, the other worker idles that long at most)."""


ONE_AT_A_TIME = "one-at-a-time"
"""The xdist group of the files that must not run beside each other."""


def _one_at_a_time(path: str) -> bool:
    return path.startswith("tests/browser/") or path == "tests/app/test_world_load.py"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    rank = {path: k for k, path in enumerate(LONGEST_FIRST)}

    def where(item: pytest.Item) -> str:
        return item.path.relative_to(config.rootpath).as_posix()

    def order(item: pytest.Item) -> int:  # a group is dealt out where its first test is
        return rank.get(where(item), len(rank))

    items.sort(key=order)  # stable: the other files keep their order, and so do the tests
    for item in items:  # --dist loadgroup: a group to a worker (a file, or the group)
        path = where(item)
        item.add_marker(pytest.mark.xdist_group(ONE_AT_A_TIME if _one_at_a_time(path) else path))


def pytest_sessionstart(session: pytest.Session) -> None:
    """Before the workers start: this code's bytecode written, and on a machine where its
    kernels were never compiled, them compiled and the committed tables' edge layers built,
    once (the workers and every station they start then load all three from disk)."""
    config = session.config
    if hasattr(config, "workerinput") or config.option.collectonly:
        return  # an xdist worker (the controller warmed up before starting it)
    _write_bytecode()
    from emma.control.warmup import compiled_here

    if compiled_here():
        return
    from emma import default_model
    from emma.control.warmup import warm_up
    from emma.ik.table_ik import TableIK
    from emma.tables.table import load_table
    from emma.world.file import load_world

    began = time.monotonic()
    model = default_model()
    ik = TableIK(model, load_table(REPO / "tables" / "default.npz", model))
    warm_up(model, ik)
    warm_up(model, ik, large_batches=True)
    world = load_world(REPO / "worlds" / "example-tank.toml").model()
    TableIK(world, load_table(REPO / "tables" / "example-tank.npz", world))  # its edge layer
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(
            f"compiled numba's kernels and built the tables' edge layers once: "
            f"{time.monotonic() - began:.0f} s (this code's first run here)"
        )


def _write_bytecode() -> None:
    """The project's modules compiled to `__pycache__`, whatever PYTHONDONTWRITEBYTECODE
    says (set on these machines, and in many containers): without it, each of the suite's
    hundreds of processes (stations, controllers, workers, simulators) compiled every module
    from source as it imported it, ~0.5 s each; Python reads the files even where it may
    not write them, and passes over one whose source changed since."""
    import compileall

    for folder in ("emma", "app", "bench", "tests"):
        compileall.compile_dir(REPO / folder, quiet=1, workers=0)
