"""The API key: every write route needs it when one is set; reads and the e-stop do not."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from _station_helpers import SMALL_JOB, assert_problem
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.settings import Settings
from app.station import Station
from emma.clock import FakeClock

KEY = "s3cret-key"
WRITES = [
    ("PUT", "/api/v1/mode", {"mode": "teleop"}),
    ("PUT", "/api/v1/target", {"x_ft": 25.0, "y_ft": 0.0, "z_ft": 10.0}),
    ("PUT", "/api/v1/joints", {"angles_deg": {"stage1_pitch": 10.0}}),
    ("PUT", "/api/v1/speed", {"speed_scale": 0.5}),
    ("POST", "/api/v1/reset", None),
    ("PUT", "/api/v1/controller/table", {"name": "spare"}),
    ("POST", "/api/v1/training-jobs", {"name": "keyed", **SMALL_JOB}),
    ("POST", "/api/v1/training-jobs/some-id/cancel", None),
]
READS = [
    "/api/v1/health",
    "/api/v1/robot",
    "/api/v1/state",
    "/api/v1/tables",
    "/api/v1/tables/default",
    "/api/v1/controller/table",
    "/api/v1/training-jobs",
]


@pytest.fixture
def keyed_client(make_settings: Callable[..., Settings]) -> Iterator[TestClient]:
    with (
        Station(make_settings(api_key=KEY), clock=FakeClock()) as station,
        TestClient(create_app(station)) as client,
    ):
        yield client


@pytest.mark.parametrize(("method", "path", "body"), WRITES)
def test_write_routes_need_the_key(
    keyed_client: TestClient, method: str, path: str, body: object
) -> None:
    response = keyed_client.request(method, path, json=body)
    problem = assert_problem(response, 401, "X-API-Key")
    assert problem["type"] == "urn:emma:problem:api-key-required"
    assert "www-authenticate" in response.headers
    response = keyed_client.request(method, path, json=body, headers={"X-API-Key": "wrong"})
    assert_problem(response, 403)


def test_the_right_key_is_accepted(keyed_client: TestClient) -> None:
    headers = {"X-API-Key": KEY}
    assert keyed_client.put("/api/v1/mode", json={"mode": "teleop"}, headers=headers).is_success
    response = keyed_client.post(
        "/api/v1/training-jobs", json={"name": "keyed", **SMALL_JOB}, headers=headers
    )
    assert response.status_code == 202
    cancel = keyed_client.post(response.json()["links"]["cancel"], headers=headers)
    assert cancel.status_code in (200, 202)


@pytest.mark.parametrize("path", READS)
def test_reads_need_no_key(keyed_client: TestClient, path: str) -> None:
    assert keyed_client.get(path).status_code == 200


def test_ik_queries_need_no_key(keyed_client: TestClient) -> None:
    response = keyed_client.post("/api/v1/ik", json={"points_ft": [[25.0, 0.0, 10.0]]})
    assert response.status_code == 200


def test_the_estop_needs_no_key(keyed_client: TestClient) -> None:
    assert keyed_client.post("/api/v1/estop").status_code == 200
