"""Heavy work never starves the tick or the heartbeat: in the example world (routing round
its contents, a 3-D table), a preview while the arm moves leaves it moving, and the docs'
sweep starts and runs, with another program's CPU-bound process on the same cores."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from _station_helpers import REPO, Serve, start_serve

SWEEP = {
    "region": {"x_min_ft": 22, "x_max_ft": 30, "y_min_ft": -6, "y_max_ft": 6},
    "spacing_ft": 1.0,
    "standoff_ft": 2.5,
}


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Serve]:
    station = start_serve(
        tmp_path_factory.mktemp("world-load"),
        REPO / "tables",
        "--no-ui",
        "--world",
        str(REPO / "worlds" / "example-tank.toml"),
        "--table",
        "example-tank",
        env={"EMMA_OPERATOR_TIMEOUT_S": "10"},
    )
    yield station
    station.process.terminate()
    station.process.wait(30)


def _fresh(world: Serve) -> None:
    world.wait(lambda: world.state()["at_rest"], "the arm at rest", timeout_s=120)
    if world.state()["estop"]:
        assert world.http.post("/api/v1/reset").status_code == 200
    assert world.http.put("/api/v1/mode", json={"mode": "robotic"}).status_code == 200


def _quiet(world: Serve) -> None:
    """No stop for a silent station, and no lost controller (the tick's own figures under
    load are the benchmark's: bench/stop.py, scenarios world_plans and sweep_start)."""
    state = world.state()
    assert not any("link lost" in r for r in state["stop_reasons"]), state["stop_reasons"]
    health = world.http.get("/api/v1/health").json()
    assert health["controller"]["restarts"] == 0, health


def test_a_preview_while_the_arm_moves_leaves_it_moving(world: Serve, neighbour: None) -> None:
    _fresh(world)
    target = {"x_ft": 30.0, "y_ft": 0.0, "z_ft": 10.0}
    assert world.http.put("/api/v1/target", json=target).status_code == 200
    world.wait(lambda: not world.state()["at_rest"], "the arm moving")
    viewer = {"Authorization": f"Bearer {world.token('watcher', 'viewer')}"}
    for _ in range(3):  # the planning the issue found holding the web tier's interpreter
        preview = world.http.post(
            "/api/v1/plan", json={"x_ft": -13.0, "y_ft": 0.0, "z_ft": 10.0}, headers=viewer
        )
        assert preview.status_code in (200, 422), preview.text
    state = world.state()
    assert state["mode"] == "robotic" and state["path_length_ft"] is not None, state
    _quiet(world)


def test_the_docs_sweep_starts_and_runs(world: Serve, neighbour: None) -> None:
    _fresh(world)
    started = world.http.post("/api/v1/tasks/sweep/start", json=SWEEP, timeout=120.0)
    assert started.status_code == 200, started.text
    time.sleep(5.0)
    task = world.state()["task"]
    assert task is not None and task["status"] in ("approaching", "running"), task
    _quiet(world)
    assert world.http.post("/api/v1/tasks/current/cancel").status_code == 200
