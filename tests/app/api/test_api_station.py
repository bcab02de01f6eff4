"""GET /health, GET /robot, GET /state, the page at / and the OpenAPI document."""

from __future__ import annotations

import math

from fastapi.testclient import TestClient

from app.api.main import create_app
from app.station import Station
from emma.arm.spec import INDEPENDENT_JOINT_NAMES, JOINT_NAMES


def test_health_names_the_active_table(client: TestClient) -> None:
    response = client.get("/api/v1/health")
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "ready"
    assert body["active_table"] == "default"
    assert body["jobs_running"] == 0


def test_robot_lists_the_joints_and_limits_in_degrees(client: TestClient) -> None:
    body = client.get("/api/v1/robot").json()
    assert body["joint_names"] == list(JOINT_NAMES)
    assert body["independent_joint_names"] == list(INDEPENDENT_JOINT_NAMES)
    stage1 = body["independent_joints"][1]
    assert stage1["name"] == "stage1_pitch"
    assert math.isclose(stage1["lower_deg"], 0.0, abs_tol=1e-9)
    assert math.isclose(stage1["upper_deg"], 45.0)
    assert math.isclose(stage1["velocity_limit_deg_s"], 4.0)
    assert math.isclose(stage1["acceleration_limit_deg_s2"], 8.0)
    assert body["tank"]["radius_ft"] == 37.5
    assert len(body["model_hash"]) == 64


def test_state_has_the_documented_fields(client: TestClient, station: Station) -> None:
    body = client.get("/api/v1/state").json()
    assert body["mode"] == "stopped"
    for field in ("angles_deg", "commanded_deg", "velocities_deg_s"):
        assert len(body[field]) == 20
    assert set(body["tcp_ft"]) == {"x_ft", "y_ft", "z_ft"}
    assert body["target_ft"] is None
    assert isinstance(body["stop_reasons"], list)
    assert isinstance(body["active_limits"], list)
    assert body["active_table"] == "default"
    assert set(body["joint_targets_deg"]) == set(INDEPENDENT_JOINT_NAMES)
    tcp = station.controller.state.tcp_ft
    assert math.isclose(body["tcp_ft"]["x_ft"], float(tcp[0]))


def test_the_page_is_served_at_station_and_the_ui_at_the_root(
    client: TestClient, station: Station
) -> None:
    response = client.get("/station")
    assert response.status_code == 200
    assert "text/html" in response.headers["content-type"]
    assert "/static/app.js" in response.text
    assert client.get("/static/app.js").status_code == 200
    # No UI runs in these tests: the root says the station is starting.
    assert client.get("/").status_code == 503
    with TestClient(create_app(station)) as stranger:
        for page in ("/", "/station"):
            response = stranger.get(page, follow_redirects=False)
            assert response.status_code == 303
            assert response.headers["location"] == f"/login?next={page}"


def test_openapi_lists_every_route(client: TestClient) -> None:
    paths = client.get("/openapi.json").json()["paths"]
    for path in (
        "/api/v1/health",
        "/api/v1/robot",
        "/api/v1/state",
        "/api/v1/mode",
        "/api/v1/target",
        "/api/v1/joints",
        "/api/v1/speed",
        "/api/v1/estop",
        "/api/v1/reset",
        "/api/v1/ik",
        "/api/v1/tables",
        "/api/v1/controller/table",
        "/api/v1/training-jobs",
        "/api/v1/training-jobs/{job_id}",
        "/api/v1/training-jobs/{job_id}/events",
        "/api/v1/training-jobs/{job_id}/cancel",
    ):
        assert path in paths, path
    assert client.get("/docs").status_code == 200


def test_unknown_route_and_method_are_problems(client: TestClient) -> None:
    response = client.get("/api/v1/nothing")
    assert response.status_code == 404
    assert response.headers["content-type"] == "application/problem+json"
    response = client.delete("/api/v1/state")
    assert response.status_code == 405
    assert response.headers["content-type"] == "application/problem+json"


def test_docs_and_redoc_load_nothing_from_another_site(client: TestClient) -> None:
    import re

    quoted = re.compile(r"""(?:src|href)=["']([^"']+)|url: ["']([^"']+)""")
    for page in ("/docs", "/redoc"):
        response = client.get(page)
        assert response.status_code == 200
        urls = [a or b for a, b in quoted.findall(response.text)]
        assert urls, page
        assert all(u.startswith("/") for u in urls), urls
        for url in urls:
            if url.startswith("/static-offline-docs/"):
                assert client.get(url).status_code == 200, url


def test_the_docs_pages_forbid_the_browser_any_other_site(client: TestClient) -> None:
    # ReDoc's bundle names its logo on a CDN: the policy keeps the browser from fetching it.
    for page in ("/docs", "/redoc"):
        policy = client.get(page).headers["content-security-policy"]
        assert "default-src 'self'" in policy and "img-src 'self' data:" in policy
    assert "content-security-policy" not in client.get("/api/v1/health").headers
