"""Tables: list, metadata, picture, activation (409 unless stopped), path-like names."""

from __future__ import annotations

import pytest
from _station_helpers import assert_problem
from fastapi.testclient import TestClient

from app.station import Station


def test_tables_lists_the_committed_tables(client: TestClient) -> None:
    tables = {t["name"]: t for t in client.get("/api/v1/tables").json()}
    assert set(tables) == {"default", "spare"}
    assert tables["default"]["active"] and not tables["spare"]["active"]
    assert tables["default"]["source"] == "committed"
    assert tables["default"]["stats"]["n_reached"] > 0
    assert tables["default"]["plot_url"] == "/api/v1/tables/default/plot.png"


def test_table_detail_has_metadata_and_figures(client: TestClient) -> None:
    body = client.get("/api/v1/tables/default").json()
    assert body["grid"]["kind"] == "plane"
    assert "model_hash" in body["meta"]
    assert body["stats"]["tcp_error_max_in"] < 1.0


def test_table_plot_is_a_png(client: TestClient) -> None:
    response = client.get("/api/v1/tables/default/plot.png")
    assert response.status_code == 200
    assert response.headers["content-type"] == "image/png"
    assert response.content.startswith(b"\x89PNG")


@pytest.mark.parametrize(
    "name", ["..%2Fetc%2Fpasswd", "a%2Fb", "..", "a.b", "%2Fetc", "x%00y", "a%20b", "-x", "x" * 65]
)
def test_path_like_table_names_are_refused(client: TestClient, name: str) -> None:
    for suffix in ("", "/plot.png"):
        response = client.get(f"/api/v1/tables/{name}{suffix}")
        assert response.status_code in (404, 422), response.text
        assert response.headers["content-type"] == "application/problem+json"
    response = client.put("/api/v1/controller/table", json={"name": name.replace("%2F", "/")})
    assert_problem(response, 422)


def test_unknown_table_is_404(client: TestClient) -> None:
    assert_problem(client.get("/api/v1/tables/nope"), 404, "default")
    assert_problem(client.get("/api/v1/tables/nope/plot.png"), 404)
    assert_problem(client.put("/api/v1/controller/table", json={"name": "nope"}), 404)


def test_activation_while_stopped_switches_the_table(client: TestClient, station: Station) -> None:
    response = client.put("/api/v1/controller/table", json={"name": "spare"})
    assert response.status_code == 200, response.text
    assert response.json()["name"] == "spare"
    assert station.active_table.name == "spare"
    assert station.controller.ik is station.active_table.ik
    assert client.get("/api/v1/controller/table").json()["name"] == "spare"
    assert client.get("/api/v1/state").json()["active_table"] == "spare"


def test_activation_while_moving_is_a_conflict(client: TestClient, station: Station) -> None:
    client.put("/api/v1/mode", json={"mode": "teleop"})
    client.put("/api/v1/joints", json={"angles_deg": {"stage1_pitch": 30.0}})
    station.controller.run_for(0.5)
    assert_problem(client.put("/api/v1/controller/table", json={"name": "spare"}), 409, "stopped")
    # Stopped but still braking: still refused until at rest.
    client.put("/api/v1/mode", json={"mode": "stopped"})
    station.controller.run_ticks(1)
    assert_problem(client.put("/api/v1/controller/table", json={"name": "spare"}), 409, "rest")
    station.controller.run_for(3.0)
    assert client.put("/api/v1/controller/table", json={"name": "spare"}).status_code == 200
    assert station.active_table.name == "default" or station.active_table.name == "spare"


def test_a_corrupt_table_is_listed_with_its_error_and_refused(
    client: TestClient, station: Station
) -> None:
    station.settings.data_tables_dir.mkdir(parents=True, exist_ok=True)
    (station.settings.data_tables_dir / "broken.npz").write_bytes(b"not a zip")
    tables = {t["name"]: t for t in client.get("/api/v1/tables").json()}
    assert tables["broken"]["error"]
    assert_problem(client.get("/api/v1/tables/broken"), 422)
    assert_problem(client.put("/api/v1/controller/table", json={"name": "broken"}), 422)
    assert station.active_table.name == "default"
