"""Training jobs through the API: the whole life of a job, cancel, queue, bad requests."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from _station_helpers import LONG_JOB, SMALL_JOB, assert_problem, signed_in_client
from fastapi.testclient import TestClient

from app.settings import Settings
from app.station import Station


def events(client: TestClient, url: str) -> Iterator[tuple[str, dict[str, Any]]]:
    """The (event, job) pairs of a job's event stream, until the server ends it."""
    with client.stream("GET", url) as response:
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/event-stream")
        name = ""
        for line in response.iter_lines():
            if line.startswith("event:"):
                name = line.split(":", 1)[1].strip()
            elif line.startswith("data:"):
                yield name, json.loads(line.split(":", 1)[1])


def test_a_job_from_creation_to_an_activated_table(client: TestClient, station: Station) -> None:
    heard: list[str] = []
    station.jobs.subscribe(lambda record: heard.append(record.status))
    response = client.post("/api/v1/training-jobs", json={"name": "small", **SMALL_JOB})
    assert response.status_code == 202, response.text
    job = response.json()
    assert response.headers["location"] == f"/api/v1/training-jobs/{job['id']}"
    assert job["status"] in ("queued", "running")
    assert job["request"]["grid"]["spacing_ft"] == 7

    seen = list(events(client, job["links"]["events"]))
    kinds = [name for name, _ in seen]
    assert kinds[0] == "status" and "progress" in kinds
    final = seen[-1][1]
    assert final["status"] == "succeeded", final
    progress = [body for name, body in seen if name == "progress"]
    assert progress[-1]["progress"]["nodes_total"] == 20
    assert 0.0 <= progress[-1]["fraction"] <= 1.0

    job = client.get(response.headers["location"]).json()
    assert job["status"] == "succeeded" and job["table"] == "small"
    assert job["finished_at"] >= job["started_at"] >= job["created_at"]
    assert job["links"]["table"] == "/api/v1/tables/small"
    listed = {t["name"]: t for t in client.get("/api/v1/tables").json()}
    assert listed["small"]["source"] == "trained"
    assert listed["small"]["stats"]["n_inside"] == 20
    assert (station.settings.data_tables_dir / "small.npz").exists()
    assert heard[0] == "queued" and "running" in heard and heard[-1] == "succeeded"
    # Finished: it cannot be cancelled, and its table's name is taken.
    assert_problem(client.post(job["links"]["cancel"]), 409, "finished")
    response = client.post("/api/v1/training-jobs", json={"name": "small", **SMALL_JOB})
    assert_problem(response, 409, "exists")

    # Activation: refused while the arm moves, accepted once it is stopped at rest.
    client.put("/api/v1/mode", json={"mode": "teleop"})
    client.put("/api/v1/joints", json={"angles_deg": {"stage2_pitch": 35.0}})
    station.controller.run_for(0.5)
    assert_problem(client.put("/api/v1/controller/table", json={"name": "small"}), 409)
    client.put("/api/v1/mode", json={"mode": "stopped"})
    station.controller.run_for(3.0)
    response = client.put("/api/v1/controller/table", json={"name": "small"})
    assert response.status_code == 200, response.text
    assert station.active_table.name == "small"
    assert client.get("/api/v1/health").json()["active_table"] == "small"


def test_cancel_a_running_job(client: TestClient, station: Station) -> None:
    job = client.post("/api/v1/training-jobs", json={"name": "long", **LONG_JOB}).json()
    stream = events(client, job["links"]["events"])
    for name, body in stream:
        if name == "progress":
            assert body["status"] == "running"
            break
    response = client.post(job["links"]["cancel"])
    assert response.status_code == 202
    assert response.json()["cancel_requested"] is True
    final = [body for _, body in stream][-1]
    assert final["status"] == "cancelled"
    assert client.get(job["links"]["self"]).json()["status"] == "cancelled"
    assert not (station.settings.data_tables_dir / "long.npz").exists()
    assert "long" not in {t["name"] for t in client.get("/api/v1/tables").json()}
    # Cancelling again is a no-op; cancelling a finished job is a conflict.
    assert client.post(job["links"]["cancel"]).status_code == 200


def test_jobs_queue_then_get_409_when_the_queue_is_full(
    make_settings: Callable[..., Settings],
) -> None:
    settings = make_settings(max_running_jobs=1, max_queued_jobs=1)
    with Station(settings) as station, signed_in_client(station) as client:
        first = client.post("/api/v1/training-jobs", json={"name": "a", **LONG_JOB}).json()
        second = client.post("/api/v1/training-jobs", json={"name": "b", **LONG_JOB}).json()
        assert first["status"] == "running" and second["status"] == "queued"
        full = client.post("/api/v1/training-jobs", json={"name": "c", **LONG_JOB})
        assert_problem(full, 409, "queued")
        # A queued job is cancelled at once.
        response = client.post(second["links"]["cancel"])
        assert response.status_code == 200 and response.json()["status"] == "cancelled"
        # The same name as a running job's table is taken.
        assert_problem(
            client.post("/api/v1/training-jobs", json={"name": "a", **LONG_JOB}), 409, "'a'"
        )
        listed = client.get("/api/v1/training-jobs").json()["jobs"]
        assert [j["name"] for j in listed] == ["b", "a"]
        queued = client.get("/api/v1/training-jobs", params={"status": "cancelled"}).json()
        assert [j["name"] for j in queued["jobs"]] == ["b"]
        client.post(first["links"]["cancel"])
    # Closing the station waited for the worker and recorded the job as cancelled.
    with Station(settings) as station:
        assert station.jobs.get(first["id"]).status == "cancelled"


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        ({"name": "x", "grid": {"kind": "plane", "spacing_ft": 0.2}}, 422, ("nodes",)),
        ({"name": "../x"}, 422, ("not allowed",)),
        ({"name": "a/b"}, 422, ("not allowed",)),
        ({"name": ""}, 422, ()),
        ({"name": "default", **SMALL_JOB}, 409, ("exists",)),
        ({"name": "x", "profile": "fastest"}, 422, ("profile",)),
        (
            {"name": "x", "settings": {"speed": 1}},
            422,
            ("settings.speed", "Extra inputs are not permitted"),
        ),
        ({"name": "x", "settings": {"decay": 2.0}}, 422, ("decay",)),
        ({"name": "x", "settings": {"solve_passes": "many"}}, 422, ("solve_passes",)),
        ({"name": "x", "seed": -1}, 422, ()),
        ({"name": "x", "seed": "one"}, 422, ()),
        ({"name": "x", "grid": {"kind": "cube"}}, 422, ()),
        ({"name": "x", "grid": {"kind": "plane", "x_range_ft": [30, 20]}}, 422, ("start",)),
        ({"name": "x", "grid": {"kind": "plane", "spacing_ft": -1}}, 422, ()),
        ({"name": "x", "grid": {"kind": "plane", "x_range_ft": [50, 60]}}, 422, ("inside",)),
        ({"name": "x", "extra": True}, 422, ()),
        ({}, 422, ()),
        ({"name": "x", "backend": {"kind": "ray"}}, 422, ("no Ray cluster", "EMMA_RAY_ADDRESS")),
        ({"name": "x", "backend": {"kind": "gpu"}}, 422, ("backend.kind",)),
        ({"name": "x", "backend": {"kind": "local", "workers": 0}}, 422, ("workers",)),
        ({"name": "x", "backend": {"address": "evil:1"}}, 422, ("backend.address",)),
        ({"name": "x", "tile_nodes": 10}, 422, ("tile_nodes",)),
    ],
)
def test_bad_job_requests_are_refused(
    client: TestClient, body: dict[str, Any], status: int, words: tuple[str, ...]
) -> None:
    if body and "grid" not in body:
        body = {**body, "grid": SMALL_JOB["grid"]}  # under the grid limit: the case itself
    assert_problem(client.post("/api/v1/training-jobs", json=body), status, *words)
    assert client.get("/api/v1/training-jobs").json()["jobs"] == []


def test_nan_in_trainer_settings_is_refused(client: TestClient) -> None:
    response = client.post(
        "/api/v1/training-jobs",
        content='{"name": "x", "settings": {"decay": NaN}}',
        headers={"content-type": "application/json"},
    )
    assert_problem(response, 422)


def test_unknown_job_is_404(client: TestClient) -> None:
    assert_problem(client.get("/api/v1/training-jobs/nope"), 404)
    assert_problem(client.get("/api/v1/training-jobs/nope/events"), 404)
    assert_problem(client.post("/api/v1/training-jobs/nope/cancel"), 404)
    response = client.get("/api/v1/training-jobs", params={"status": "lost"})
    assert_problem(response, 422)


def test_a_dome_grid_is_checked_like_a_plane_grid(client: TestClient, station: Station) -> None:
    station.jobs.validate({"name": "dome", "grid": {"kind": "dome", "spacing_ft": 6.0}})
    response = client.post(
        "/api/v1/training-jobs", json={"name": "dome", "grid": {"kind": "dome", "spacing_ft": 0.1}}
    )
    assert_problem(response, 422, "nodes")


def test_a_job_trains_its_tiles_on_a_local_pool_and_reports_each(
    client: TestClient, station: Station
) -> None:
    body = {
        "name": "ring",
        "grid": {
            "kind": "volume",
            "r_range_ft": [20, 30],
            "z_range_ft": [1, 21],
            "spacing_ft": 5.0,
        },
        "settings": {"solve_passes": 4, "coevolution_passes": 8, "reachability_restarts": 1},
        "backend": {"kind": "local", "workers": 2},
        "tile_nodes": 64,
    }
    response = client.post("/api/v1/training-jobs", json=body)
    assert response.status_code == 202, response.text
    job = response.json()
    assert job["request"]["backend"] == {"kind": "local", "workers": 2}
    seen = list(events(client, job["links"]["events"]))
    assert seen[-1][1]["status"] == "succeeded", seen[-1][1]
    progress = [body["progress"] for name, body in seen if name == "progress"]
    assert progress[-1]["tiles_total"] > 4
    assert progress[-1]["tiles_done"] == progress[-1]["tiles_total"]
    table = client.get("/api/v1/tables/ring").json()
    assert table["stats"]["n_reached"] > 0
