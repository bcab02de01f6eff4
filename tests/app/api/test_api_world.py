"""The station in a world with contents: `GET /world`, the committed example world and its
table, and a table of another world refused."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from _station_helpers import REPO, signed_in_client

from app.settings import Settings
from app.station import Station
from emma.control.clock import FakeClock
from emma.errors import ModelMismatchError

EXAMPLE_WORLD = REPO / "worlds" / "example-tank.toml"


def test_the_empty_tank_is_the_default_world(client: Any) -> None:
    world = client.get("/api/v1/world").json()
    assert (world["name"], world["objects"], world["waste"]) == ("empty", [], None)
    assert world["active_table_fits"] is True


def test_the_example_world_runs_on_its_committed_table(
    make_settings: Callable[..., Settings], clock: FakeClock
) -> None:
    settings = make_settings(world=EXAMPLE_WORLD, tables_dir=REPO / "tables", table="example-tank")
    with Station(settings, clock=clock) as station, signed_in_client(station, "viewer") as c:
        world = c.get("/api/v1/world").json()
        assert world["name"] == "example-tank" and world["active_table_fits"] is True
        kinds = {o["name"]: o["kind"] for o in world["objects"]}
        assert kinds["airlift-circulator"] == "cylinder" and len(kinds) == 5
        assert world["waste"]["source"] == "example-waste.stl"
        assert world["hash"] == station.model.tank.contents_hash
        # The limiter and the state know the contents: the arm's clearance is from them too.
        station.controller.run_for(0.1)
        state = c.get("/api/v1/state").json()
        assert state["clearance"]["tank_ft"] > 0
        # A sweep over a patch of the waste, planned and previewed (no motion).
        region = {"x_min_ft": 18.0, "x_max_ft": 24.0, "y_min_ft": -3.0, "y_max_ft": 3.0}
        sweep = c.post("/api/v1/tasks/sweep", json={"region": region, "standoff_ft": 3.0})
        assert sweep.status_code == 200, sweep.text
        plan = sweep.json()
        assert plan["lines"] == 6 and plan["points"] == len(plan["path_ft"]) > 20
        assert 0 < plan["coverage"] <= 1 and plan["duration_s"] > plan["length_ft"]
        far = {**region, "x_min_ft": -3.0, "x_max_ft": 3.0}
        refused = c.post("/api/v1/tasks/sweep", json={"region": far, "standoff_ft": 3.0})
        assert refused.status_code == 422 and "can be reached" in refused.json()["detail"]
        upside = {**region, "x_max_ft": 10.0}
        refused = c.post("/api/v1/tasks/sweep", json={"region": upside})
        assert refused.status_code == 422 and "min < max" in refused.json()["detail"]
        bad = c.post("/api/v1/tasks/sweep", json={"region": region, "spacing_ft": "1"})
        assert bad.status_code == 422  # strict: a string is not a number


def test_a_table_of_another_world_is_refused_at_start(
    make_settings: Callable[..., Settings], clock: FakeClock
) -> None:
    settings = make_settings(world=EXAMPLE_WORLD)  # the default table: the empty tank's
    with pytest.raises(ModelMismatchError, match=r"trained for another world.*no table here"):
        Station(settings, clock=clock)
    # With the repository's tables, the refusal names the one that fits.
    settings = make_settings(world=EXAMPLE_WORLD, tables_dir=REPO / "tables")
    with pytest.raises(ModelMismatchError, match=r"for this world: example-tank \(--table"):
        Station(settings, clock=clock)


def test_a_bad_world_file_stops_the_start_with_its_line(
    make_settings: Callable[..., Settings], clock: FakeClock, tmp_path: Path
) -> None:
    bad = tmp_path / "w.toml"
    bad.write_text('format = "emma-world/1"\nname = "w"\n\n[[object]]\nname = "x"\nkind = "cone"\n')
    from emma.world.file import WorldFileError

    with pytest.raises(WorldFileError, match=r"w\.toml:6: object\[0\]\.kind"):
        Station(make_settings(world=bad), clock=clock)


def test_a_sweep_runs_pauses_resumes_and_cancels_through_the_api(
    make_settings: Callable[..., Settings], clock: FakeClock
) -> None:
    settings = make_settings(world=EXAMPLE_WORLD, tables_dir=REPO / "tables", table="example-tank")
    with Station(settings, clock=clock) as station, signed_in_client(station, "operator") as c:
        body = {
            "region": {"x_min_ft": 18.0, "x_max_ft": 22.0, "y_min_ft": -2.0, "y_max_ft": 2.0},
            "standoff_ft": 3.0,
        }
        refused = c.post("/api/v1/tasks/sweep/start", json=body)
        assert refused.status_code == 409 and "robotic" in refused.json()["detail"]
        assert c.put("/api/v1/mode", json={"mode": "robotic"}).status_code == 200
        started = c.post("/api/v1/tasks/sweep/start", json=body)
        assert started.status_code == 200, started.text
        station.controller.run_ticks(1)  # a stepped clock: the command shows next tick
        task = c.get("/api/v1/state").json()["task"]
        assert task["kind"] == "sweep" and task["status"] == "approaching"
        assert task["length_ft"] > 0 and task["approach_ft"] > 0
        for _ in range(600):
            station.controller.run_for(0.5)
            if c.get("/api/v1/state").json()["task"]["status"] == "running":
                break
        assert c.post("/api/v1/tasks/current/pause").status_code == 200
        station.controller.run_for(5.0)
        paused = c.get("/api/v1/state").json()
        assert paused["task"]["status"] == "paused" and paused["at_rest"]
        assert c.post("/api/v1/tasks/current/resume").status_code == 200
        station.controller.run_for(1.0)
        assert c.get("/api/v1/state").json()["task"]["status"] == "running"
        c.post("/api/v1/tasks/current/cancel")
        station.controller.run_for(5.0)
        ended = c.get("/api/v1/state").json()
        assert ended["task"]["status"] == "ended" and ended["task"]["note"] == "cancelled"
        assert ended["mode"] == "robotic" and ended["at_rest"]
        again = c.post("/api/v1/tasks/current/resume")
        assert again.status_code == 409 and "no task is running" in again.json()["detail"]
        station.audit.flush()
        kinds = [r.kind for r in station.audit.query(newest_first=False)]
        assert kinds.count("sweep") == 2 and "task-pause" in kinds and "task-cancel" in kinds
    with Station(settings, clock=clock) as station, signed_in_client(station, "viewer") as c:
        assert c.post("/api/v1/tasks/current/pause").status_code == 403
