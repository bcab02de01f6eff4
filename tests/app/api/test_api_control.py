"""The controller routes: mode, target, joints, speed, e-stop and reset, good and bad input."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from _station_helpers import assert_problem
from fastapi.testclient import TestClient

from app.station import Station


def after_tick(client: TestClient, station: Station) -> dict[str, Any]:
    """One controller tick (fake clock), then the state: a command shows on the next tick."""
    station.controller.run_ticks(1)
    return dict(client.get("/api/v1/state").json())


def test_mode_switches(client: TestClient, station: Station) -> None:
    for mode in ("teleop", "robotic", "stopped"):
        response = client.put("/api/v1/mode", json={"mode": mode})
        assert response.status_code == 200
        assert after_tick(client, station)["mode"] == mode


@pytest.mark.parametrize(
    "body",
    [{"mode": "fast"}, {"mode": 3}, {}, {"mode": "teleop", "extra": 1}, [], "teleop"],
)
def test_bad_mode_is_refused_with_a_problem(client: TestClient, body: Any) -> None:
    assert_problem(client.put("/api/v1/mode", json=body), 422)


def test_joints_move_the_arm_in_teleop(client: TestClient, station: Station) -> None:
    client.put("/api/v1/mode", json={"mode": "teleop"})
    response = client.put("/api/v1/joints", json={"angles_deg": {"stage1_pitch": 18.0}})
    assert response.status_code == 200
    assert math.isclose(after_tick(client, station)["joint_targets_deg"]["stage1_pitch"], 18.0)
    station.controller.run_for(3.0)
    body = client.get("/api/v1/state").json()
    assert abs(body["angles_deg"][1] - 18.0) < 0.05


def test_joints_outside_teleop_are_a_conflict(client: TestClient) -> None:
    response = client.put("/api/v1/joints", json={"angles_deg": {"stage1_pitch": 18.0}})
    assert_problem(response, 409, "teleop")


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ({"angles_deg": {"stage1_pitch": 90}}, ("0 .. 45",)),
        ({"angles_deg": {"mast_roll": -181}}, ("-180 .. 180",)),
        ({"angles_deg": {"elbow": 1}}, ("stage1_pitch",)),
        ({"angles_deg": {"stage1_pitch": "high"}}, ()),
        ({"angles_deg": {}}, ()),
        ({"angles_deg": [1, 2]}, ()),
        ({"angles_deg": {"stage1_pitch": None}}, ()),
    ],
)
def test_bad_joint_targets_are_refused_and_nothing_moves(
    client: TestClient, station: Station, body: Any, words: tuple[str, ...]
) -> None:
    client.put("/api/v1/mode", json={"mode": "teleop"})
    before = station.controller.state.joint_targets.copy()
    assert_problem(client.put("/api/v1/joints", json=body), 422, *words)
    station.controller.run_for(0.5)
    assert np.array_equal(station.controller.state.joint_targets, before)
    assert not station.controller.state.dq_commanded.any()


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_numbers_are_refused(client: TestClient, token: str) -> None:
    client.put("/api/v1/mode", json={"mode": "teleop"})
    raw = '{"angles_deg": {"stage1_pitch": TOKEN}}'.replace("TOKEN", token)
    response = client.put(
        "/api/v1/joints", content=raw, headers={"content-type": "application/json"}
    )
    assert_problem(response, 422, "finite")
    raw = '{"x_ft": TOKEN, "y_ft": 0, "z_ft": 10}'.replace("TOKEN", token)
    response = client.put(
        "/api/v1/target", content=raw, headers={"content-type": "application/json"}
    )
    assert_problem(response, 422, "finite")


def test_malformed_json_is_a_problem(client: TestClient) -> None:
    response = client.put(
        "/api/v1/target", content="{x_ft: 1", headers={"content-type": "application/json"}
    )
    assert_problem(response, 422)


def test_target_moves_the_tcp_there_in_robotic_mode(client: TestClient, station: Station) -> None:
    client.put("/api/v1/mode", json={"mode": "robotic"})
    tcp = client.get("/api/v1/state").json()["tcp_ft"]
    target = {"x_ft": tcp["x_ft"] + 1.0, "y_ft": 0.0, "z_ft": tcp["z_ft"] - 1.0}
    response = client.put("/api/v1/target", json=target)
    assert response.status_code == 200, response.text
    assert after_tick(client, station)["target_ft"] == pytest.approx(target)
    station.controller.run_for(8.0)
    tcp = client.get("/api/v1/state").json()["tcp_ft"]
    distance = math.dist(
        (tcp["x_ft"], tcp["y_ft"], tcp["z_ft"]), (target["x_ft"], 0.0, target["z_ft"])
    )
    assert distance < 1.0 / 12.0


def test_target_out_of_the_workspace_names_the_nearest_point(
    client: TestClient, station: Station
) -> None:
    client.put("/api/v1/mode", json={"mode": "robotic"})
    response = client.put("/api/v1/target", json={"x_ft": 5.0, "y_ft": 0.0, "z_ft": 20.0})
    body = assert_problem(response, 422, "nearest")
    assert body["type"] == "urn:emma:problem:out-of-workspace"
    assert set(body["nearest_ft"]) == {"x_ft", "y_ft", "z_ft"}
    station.controller.run_for(0.5)
    assert station.controller.state.target_ft is None


@pytest.mark.parametrize(
    "body",
    [
        {"x_ft": 20.0, "y_ft": 0.0},
        {"x_ft": "a", "y_ft": 0.0, "z_ft": 1.0},
        {"x_ft": 1e9, "y_ft": 0.0, "z_ft": 1.0},
        {"x_ft": 20.0, "y_ft": 0.0, "z_ft": 10.0, "w_ft": 1.0},
    ],
)
def test_bad_targets_are_refused(client: TestClient, body: Any) -> None:
    client.put("/api/v1/mode", json={"mode": "robotic"})
    assert_problem(client.put("/api/v1/target", json=body), 422)


def test_speed_scale(client: TestClient, station: Station) -> None:
    response = client.put("/api/v1/speed", json={"speed_scale": 0.5})
    assert response.status_code == 200
    assert after_tick(client, station)["speed_scale"] == 0.5
    for bad in (0.0, 1.5, -1, "fast", None):
        assert_problem(client.put("/api/v1/speed", json={"speed_scale": bad}), 422)


def test_estop_latches_and_reset_clears_it_without_restarting_motion(
    client: TestClient, station: Station
) -> None:
    client.put("/api/v1/mode", json={"mode": "teleop"})
    client.put("/api/v1/joints", json={"angles_deg": {"stage1_pitch": 40.0}})
    station.controller.run_for(1.0)
    response = client.post("/api/v1/estop")
    assert response.status_code == 200
    state = after_tick(client, station)
    assert state["estop"] is True
    assert state["mode"] == "stopped"
    station.controller.run_for(3.0)
    state = client.get("/api/v1/state").json()
    assert state["at_rest"] and state["stop_reasons"]
    assert_problem(client.put("/api/v1/mode", json={"mode": "teleop"}), 409, "e-stop")
    response = client.post("/api/v1/reset")
    assert response.status_code == 200
    state = after_tick(client, station)
    assert state["estop"] is False
    assert state["mode"] == "stopped"


def test_motion_commands_get_409_while_a_browser_holds_control(
    client: TestClient, station: Station
) -> None:
    assert station.controller.claim_operator("browser-1")
    for method, path, body in (
        ("PUT", "/api/v1/mode", {"mode": "teleop"}),
        ("PUT", "/api/v1/target", {"x_ft": 25.0, "y_ft": 0.0, "z_ft": 10.0}),
        ("PUT", "/api/v1/joints", {"angles_deg": {"stage1_pitch": 10.0}}),
        ("PUT", "/api/v1/speed", {"speed_scale": 0.5}),
        ("POST", "/api/v1/reset", None),
        ("PUT", "/api/v1/controller/table", {"name": "spare"}),
    ):
        response = client.request(method, path, json=body)
        assert_problem(response, 409, "browser-1")
    # The e-stop is accepted from anyone, always.
    response = client.post("/api/v1/estop")
    assert response.status_code == 200
    assert after_tick(client, station)["estop"] is True
    station.controller.release_operator("browser-1")
    assert client.put("/api/v1/speed", json={"speed_scale": 0.5}).status_code == 200


def test_timing_gives_tick_periods_and_late_ticks(
    client: TestClient, station: Station, clock: Any
) -> None:
    station.controller.run_ticks(100)
    since = station.controller.state.tick
    station.controller.run_ticks(10)
    clock.advance(0.08)  # the next tick comes 80 ms after the one before: late, 3 slots missed
    station.controller.run_ticks(1)
    body = client.get("/api/v1/controller/timing", params={"since_tick": since}).json()
    assert body["ticks"] == 11 and body["first_tick"] == since + 1
    assert body["nominal_period_ms"] == pytest.approx(20.0)
    assert body["period_ms"]["p50"] == pytest.approx(20.0)
    assert body["period_ms"]["max"] == pytest.approx(80.0)
    assert body["late_ticks"] == 1 and body["missed_ticks"] == 3
    state = client.get("/api/v1/state").json()
    assert state["late_ticks"] == 1 and state["worst_period_ms"] == pytest.approx(80.0)
    assert_problem(client.get("/api/v1/controller/timing", params={"since_tick": -1}), 422)


def test_plan_previews_a_target_without_moving_the_arm(
    client: TestClient, station: Station
) -> None:
    client.put("/api/v1/mode", json={"mode": "robotic"})
    station.controller.run_ticks(2)
    tcp = client.get("/api/v1/state").json()["tcp_commanded_ft"]
    target = {"x_ft": tcp["x_ft"] + 2.0, "y_ft": tcp["y_ft"], "z_ft": tcp["z_ft"] - 1.0}
    body = client.post("/api/v1/plan", json=target).json()
    assert body["reaches_target"] and body["distance_ft"] == pytest.approx(math.sqrt(5.0), rel=1e-6)
    assert body["length_ft"] >= body["distance_ft"] - 1e-9 and body["duration_s"] > 0
    assert len(body["joints"]) == 11 and body["largest_joint"] in {
        j["name"] for j in body["joints"]
    }
    assert body["path_ft"][-1] == pytest.approx(list(target.values()), abs=1e-3)
    station.controller.run_ticks(10)
    state = client.get("/api/v1/state").json()
    assert state["target_ft"] is None and state["at_rest"]
    assert_problem(client.post("/api/v1/plan", json={"x_ft": "a"}), 422)
