"""POST /ik: batch IK from the active table, no motion."""

from __future__ import annotations

import numpy as np
import pytest
from _station_helpers import assert_problem
from fastapi.testclient import TestClient

from app.station import Station


def test_ik_answers_reachable_points_within_the_tolerance(
    client: TestClient, station: Station
) -> None:
    table = station.active_table.table
    nodes = np.asarray(table.nodes)[np.asarray(table.reached)][:5]
    response = client.post("/api/v1/ik", json={"points_ft": nodes.tolist()})
    assert response.status_code == 200, response.text
    body = response.json()
    assert len(body["angles_deg"]) == len(nodes) and len(body["angles_deg"][0]) == 20
    assert all(body["ok"])
    assert max(body["error_ft"]) < 1.0 / 12.0
    tcp = station.model.tcp(np.radians(np.array(body["angles_deg"])))
    assert np.allclose(tcp, nodes, atol=1.0 / 12.0)


def test_ik_does_not_move_the_arm(client: TestClient, station: Station) -> None:
    before = station.controller.state.q_commanded.copy()
    client.post("/api/v1/ik", json={"points_ft": [[25.0, 0.0, 10.0]]})
    station.controller.run_for(0.5)
    assert np.array_equal(station.controller.state.q_commanded, before)
    assert station.controller.state.target_ft is None


def test_ik_out_of_workspace_is_an_answer_with_the_nearest_point(client: TestClient) -> None:
    body = client.post("/api/v1/ik", json={"points_ft": [[3.0, 0.0, 20.0]]}).json()
    assert body["ok"] == [False]
    assert body["reason"][0]
    assert len(body["nearest_ft"][0]) == 3
    assert body["extrapolated"] == [False] and body["hull_distance_ft"][0] > 0


def test_ik_beyond_the_reached_cells_is_marked_extrapolated(
    client: TestClient, station: Station
) -> None:
    # A point the active table's IK answers beyond its reached cells, by the mast.
    r, z = np.meshgrid(np.linspace(14.0, 18.0, 9), np.linspace(1.0, 29.0, 29))
    points = np.stack([r.ravel(), np.zeros(r.size), z.ravel()], axis=-1)
    answer = station.active_table.ik.solve(points)
    point = points[np.flatnonzero(answer.extrapolated & answer.ok)[0]]
    body = client.post("/api/v1/ik", json={"points_ft": [point.tolist(), [25.0, 0.0, 12.0]]})
    body = body.json()
    assert body["ok"] == [True, True] and body["extrapolated"] == [True, False]
    assert body["hull_distance_ft"][0] > 0 and body["hull_distance_ft"][1] == 0
    assert body["nearest_ft"][0] == point.tolist()


def test_ik_refine_off_returns_the_interpolation(client: TestClient) -> None:
    body = client.post(
        "/api/v1/ik", json={"points_ft": [[25.5, 0.0, 10.5]], "refine": False, "include_raw": True}
    ).json()
    assert body["angles_deg"] == body["raw_angles_deg"]
    refined = client.post("/api/v1/ik", json={"points_ft": [[25.5, 0.0, 10.5]]}).json()
    assert refined["raw_angles_deg"] is None
    assert refined["error_ft"][0] <= body["error_ft"][0]


def test_ik_batch_of_a_thousand_points(client: TestClient) -> None:
    rng = np.random.default_rng(0)
    points = np.stack(
        [rng.uniform(18, 33, 1000), np.zeros(1000), rng.uniform(4, 25, 1000)], axis=-1
    )
    body = client.post("/api/v1/ik", json={"points_ft": points.tolist()}).json()
    assert len(body["ok"]) == 1000


@pytest.mark.parametrize(
    "body",
    [
        {"points_ft": []},
        {"points_ft": [[1.0, 2.0]]},
        {"points_ft": [[1.0, 2.0, "z"]]},
        {"points_ft": [[1.0, 2.0, 3.0]] * 10_001},
        {"points_ft": [[1.0, 2.0, 3.0]], "refine": "maybe"},
        {"points": [[1.0, 2.0, 3.0]]},
    ],
)
def test_bad_ik_requests_are_refused(client: TestClient, body: object) -> None:
    assert_problem(client.post("/api/v1/ik", json=body), 422)


def test_nan_points_are_refused(client: TestClient) -> None:
    response = client.post(
        "/api/v1/ik",
        content='{"points_ft": [[NaN, 0, 1]]}',
        headers={"content-type": "application/json"},
    )
    assert_problem(response, 422, "finite")


def test_ik_answers_match_their_schema_slice_by_slice(client: TestClient, station: Station) -> None:
    from app.api import convert
    from app.api.schemas.responses import IKOut

    rng = np.random.default_rng(1)
    n = 2 * convert.JSON_SLICE_ROWS + 7  # more than one slice, and a partial one
    points = np.stack([rng.uniform(16, 34, n), np.zeros(n), rng.uniform(2, 28, n)], axis=-1)
    # Some beyond the table and the tank (each a continuation of milliseconds: a few).
    points[::97] = np.stack([rng.uniform(5, 40, n), np.zeros(n), rng.uniform(-5, 35, n)], -1)[::97]
    response = client.post("/api/v1/ik", json={"points_ft": points.tolist(), "include_raw": True})
    body = IKOut.model_validate_json(response.content)
    result = station.active_table.ik.solve(points)
    assert len(body.angles_deg) == n and len(body.raw_angles_deg or []) == n
    np.testing.assert_allclose(np.array(body.nearest_ft), result.nearest_ft)
    error = np.asarray(result.error_ft, dtype=float)
    assert [e is None for e in body.error_ft] == (~np.isfinite(error)).tolist()


def test_ik_request_body_is_in_the_openapi_description(client: TestClient) -> None:
    operation = client.get("/openapi.json").json()["paths"]["/api/v1/ik"]["post"]
    schema = operation["requestBody"]["content"]["application/json"]["schema"]
    assert "points_ft" in schema["properties"] and schema["required"] == ["points_ft"]


def test_ik_body_that_is_not_json_is_a_problem(client: TestClient) -> None:
    for content in (b"{bad", b"\xff\xfe", b""):
        response = client.post(
            "/api/v1/ik", content=content, headers={"content-type": "application/json"}
        )
        assert_problem(response, 422)
