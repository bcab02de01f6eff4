"""Editing the world through REST: one object per resource, only with the arm stopped at
rest, the table impact reported, every change recorded with who made it, the edited world
saved, the controller's limiter on the new contents, and the table IK refused while the
active table was trained for another world (until an undo or a fitting table)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from _station_helpers import REPO, signed_in_client
from test_api_jobs import events

from app.settings import Settings
from app.station import Station
from emma.arm.clearance import tank_clearances
from emma.control.clock import FakeClock
from emma.world.file import load_world

EXAMPLE_WORLD = REPO / "worlds" / "example-tank.toml"
# A vertical pipe in the plane the arm works in at home (mast angle 0): clear of the arm
# where it stands, but in the way of many of the table's configurations.
PIPE = {
    "kind": "cylinder",
    "start_ft": [30.0, 0.0, 0.0],
    "end_ft": [30.0, 0.0, 28.0],
    "radius_ft": 0.5,
}
BOX = {"kind": "box", "center_ft": [-20.0, 5.0, 3.0], "size_ft": [2.0, 3.0, 4.0], "yaw_deg": 30.0}


def put(client: Any, name: str, body: dict[str, Any]) -> Any:
    return client.put(f"/api/v1/world/objects/{name}", json=body)


def test_an_added_pipe_reports_its_impact_saves_the_world_and_parks_the_table(
    station: Station, client: Any
) -> None:
    before = float(tank_clearances(station.model, station.model.chain_points(
        np.asarray(station.controller.state.q_measured)[None]))[0])  # fmt: skip
    added = put(client, "pipe-1", PIPE)
    assert added.status_code == 201, added.text
    change = added.json()
    assert change["created"] is True and change["object"]["radius_ft"] == 0.5
    assert change["world"]["revision"] == 1
    table = change["table"]
    assert table["name"] == "default" and table["fits"] is False
    assert 0 < table["nodes_invalidated"] < table["nodes_reached"]
    # Saved, self-contained, reading back to the same world.
    saved = load_world(change["saved_to"])
    assert saved.hash == change["world"]["hash"] == station.world.hash
    assert [o.name for o in saved.objects] == ["pipe-1"]
    # The controller runs the new contents: its clearance is from the pipe now.
    station.controller.run_for(0.05)
    state = client.get("/api/v1/state").json()
    assert state["clearance"]["tank_ft"] < before
    world = client.get("/api/v1/world").json()
    assert world["active_table_fits"] is False and world["revision"] == 1
    assert client.get("/api/v1/world/objects/pipe-1").json()["end_ft"] == [30.0, 0.0, 28.0]

    # The table IK is refused, saying why and what to do; teleop still moves.
    ik = client.post("/api/v1/ik", json={"points_ft": [[25.0, 0.0, 15.0]]})
    assert ik.status_code == 409 and ik.json()["type"].endswith("table-not-for-world")
    assert "retrain it for this world" in ik.json()["detail"]
    assert client.put("/api/v1/mode", json={"mode": "robotic"}).status_code == 200
    target = client.put("/api/v1/target", json={"x_ft": 25.0, "y_ft": 0.0, "z_ft": 16.0})
    assert target.status_code == 409 and "trained for another world" in target.json()["detail"]
    assert client.put("/api/v1/mode", json={"mode": "teleop"}).status_code == 200
    moved = client.put("/api/v1/joints", json={"angles_deg": {"mast_roll": 2.0}})
    assert moved.status_code == 200, moved.text

    # Not while the mode is teleop; the world is unchanged.
    refused = put(client, "pipe-1", {**PIPE, "radius_ft": 0.7})
    assert refused.status_code == 409 and refused.json()["type"].endswith("arm-not-stopped")
    assert station.world.object("pipe-1").radius_ft == 0.5  # type: ignore[union-attr]

    # Removing it is an undo: the empty tank again, and the table fits and serves.
    client.put("/api/v1/mode", json={"mode": "stopped"})
    station.controller.run_for(3.0)
    removed = client.delete("/api/v1/world/objects/pipe-1")
    assert removed.status_code == 200, removed.text
    assert removed.json()["object"] is None and removed.json()["table"]["fits"] is True
    assert removed.json()["world"]["revision"] == 2 and not station.world.objects
    assert client.post("/api/v1/ik", json={"points_ft": [[25.0, 0.0, 15.0]]}).status_code == 200


def test_edits_are_recorded_with_who_made_them_and_need_an_engineer(station: Station) -> None:
    with signed_in_client(station, "operator") as operator:
        refused = put(operator, "box-1", BOX)
        assert refused.status_code == 403
    with signed_in_client(station, "engineer") as engineer:
        assert put(engineer, "box-1", BOX).status_code == 201
        moved = put(engineer, "box-1", {**BOX, "center_ft": [-21.0, 5.0, 3.0]})
        assert moved.status_code == 200 and moved.json()["created"] is False
        assert moved.json()["world"]["revision"] == 2
    station.audit.flush()
    records = station.audit.query(kind="world")
    outcomes = [(r.user, r.role, r.outcome) for r in records]
    assert len(records) == 3
    assert ("operator1", "operator", "refused") in outcomes
    assert outcomes.count(("engineer1", "engineer", "accepted")) == 2, outcomes
    assert any(r.params.get("center_ft") == [-21.0, 5.0, 3.0] for r in records)


def test_an_object_where_the_arm_stands_is_refused_and_nothing_changes(
    station: Station, client: Any
) -> None:
    # Round the arm's second stage at home.
    clash = {"kind": "cylinder", "start_ft": [10.0, -3.0, 10.0], "end_ft": [10.0, 3.0, 10.0],
             "radius_ft": 1.0}  # fmt: skip
    refused = put(client, "clash", clash)
    assert refused.status_code == 409, refused.text
    assert refused.json()["type"].endswith("world-edit-refused")
    assert "where it stands" in refused.json()["detail"]
    assert station.world.revision == 0 and not station.model.tank.obstacles
    assert station.table_fits


def test_bad_objects_are_refused_with_what_is_wrong(client: Any) -> None:
    cases = [
        ({**PIPE, "kind": "sphere"}, "kind"),
        ({**PIPE, "radius_ft": "1"}, "radius_ft"),
        ({**PIPE, "radius_ft": 0.0}, "radius_ft"),
        ({**PIPE, "end_ft": [30.0, 0.0]}, "end_ft"),
        ({**PIPE, "end_ft": PIPE["start_ft"]}, "start_ft and end_ft must differ"),
        ({**BOX, "size_ft": [1.0, -1.0, 1.0]}, "size_ft"),
        ({**PIPE, "colour": "red"}, "colour"),
    ]
    for body, words in cases:
        answer = put(client, "bad", body)
        assert answer.status_code == 422, (body, answer.text)
        assert words in answer.text, (words, answer.text)
    assert put(client, "no/slash", PIPE).status_code in (404, 422)
    name = put(client, "-leading", PIPE)
    assert name.status_code == 422 and "is not allowed" in name.json()["detail"]
    missing = client.delete("/api/v1/world/objects/nothing")
    assert missing.status_code == 404 and "no object 'nothing'" in missing.json()["detail"]
    assert client.get("/api/v1/world/objects/nothing").status_code == 404
    # A pipe outside the tank does not fit it.
    outside = put(client, "far", {**PIPE, "start_ft": [50.0, 0.0, 0.0], "end_ft": [50.0, 0.0, 9.0]})
    assert outside.status_code == 422, outside.text
    assert client.get("/api/v1/world").json()["revision"] == 0


def test_after_moving_a_pipe_a_retraining_job_gives_a_table_that_fits(
    make_settings: Callable[..., Settings], clock: FakeClock
) -> None:
    settings = make_settings(world=EXAMPLE_WORLD, tables_dir=REPO / "tables", table="example-tank")
    with Station(settings, clock=clock) as station, signed_in_client(station, "engineer") as c:
        pipe = c.get("/api/v1/world/objects/transfer-pipe").json()
        moved = {k: v for k, v in pipe.items() if k != "name"}
        moved["start_ft"] = [pipe["start_ft"][0] + 2.0, *pipe["start_ft"][1:]]
        moved["end_ft"] = [pipe["end_ft"][0] + 2.0, *pipe["end_ft"][1:]]
        change = put(c, "transfer-pipe", moved).json()
        assert change["table"]["fits"] is False and change["table"]["nodes_invalidated"] > 0
        # A volume table can only be retrained from a table of a world the station ran.
        plane = c.post("/api/v1/training-jobs", json={"name": "p", "from_table": "default"})
        assert plane.status_code == 422 and "volume tables" in plane.json()["detail"]
        job = c.post("/api/v1/training-jobs", json={"name": "moved", "from_table": "example-tank"})
        assert job.status_code == 202, job.text
        assert job.json()["request"]["grid"]["from_table"] == "example-tank"
        final = [body for _, body in events(c, job.json()["links"]["events"])][-1]
        assert final["status"] == "succeeded", final
        report = final["progress"]["retrain"]
        assert 0 < report["retrained"] < report["kept"]
        activated = c.put("/api/v1/controller/table", json={"name": "moved"})
        assert activated.status_code == 200, activated.text
        assert c.get("/api/v1/world").json()["active_table_fits"] is True
        answer = c.post("/api/v1/ik", json={"points_ft": [[-8.0, 24.0, 12.0]]})
        assert answer.status_code == 200, answer.text
        # The table of the world before the edit is refused now.
        old = c.put("/api/v1/controller/table", json={"name": "example-tank"})
        assert old.status_code == 422 and "another world" in old.json()["detail"]
