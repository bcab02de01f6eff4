"""Servo jogging over REST: the HTTP form and the websocket, their rules (robotic mode, an
operator, control, the page's origin), bad input, and one audit record per jog."""

from __future__ import annotations

import json
import time
from typing import Any

import pytest
from _station_helpers import assert_problem, signed_in_client, token_for
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.station import Station


def robotic(client: TestClient, station: Station) -> None:
    assert client.put("/api/v1/mode", json={"mode": "robotic"}).status_code == 200
    station.controller.run_ticks(1)


def servo_records(station: Station) -> list[Any]:
    station.audit.flush()
    return [r for r in station.audit.query(kind="servo", newest_first=False, requests=True)]


def wait_for(predicate: Any, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline
        time.sleep(0.01)


def test_the_http_form_jogs_the_tcp_and_lapses(client: TestClient, station: Station) -> None:
    robotic(client, station)
    start = client.get("/api/v1/state").json()["tcp_commanded_ft"]
    for _ in range(40):
        response = client.post("/api/v1/servo", json={"velocity_ft_s": [0.0, 0.0, 0.3]})
        assert response.status_code == 200
        station.controller.run_ticks(1)
    body = client.get("/api/v1/state").json()
    assert body["servo"]["active"] and body["servo"]["messages"] == 40
    assert body["servo"]["commanded_ft_s"] == pytest.approx([0.0, 0.0, 0.3])
    assert body["tcp_commanded_ft"]["z_ft"] > start["z_ft"] + 0.1, body["servo"]["held"]
    assert body["tcp_commanded_ft"]["x_ft"] == pytest.approx(start["x_ft"], abs=1e-6)
    # No more commands: the dead-man lets go and the arm comes to rest.
    station.controller.run_for(2.0)
    body = client.get("/api/v1/state").json()
    assert body["at_rest"] and not body["servo"]["active"]
    assert "dead-man" in body["servo"]["ended"]
    wait_for(lambda: len(servo_records(station)) == 2)
    requested, done = servo_records(station)
    assert requested.outcome == "requested" and done.outcome == "accepted"
    assert done.params["request"] == requested.seq and done.params["messages"] == 40
    assert done.params["travelled_ft"] > 0.1 and "dead-man" in done.params["ended"]


BAD_BODIES: list[tuple[Any, tuple[str, ...]]] = [
    ({"velocity_ft_s": [0.1, 0.2]}, ("velocity_ft_s",)),
    ({"velocity_ft_s": [0.1, 0.2, "up"]}, ()),
    ({"velocity_ft_s": [0.1, 0.2, 11.0]}, ("10",)),
    ({"velocity_ft_s": [0.1, 0.0, 0.0], "frame": "world"}, ("frame",)),
    ({"velocity_ft_s": [0.1, 0.0, 0.0], "pitch_deg_s": 3}, ()),
    ({"velocity_ft_s": [0.1, 0.0, 0.0], "gripper_deg_s": 100}, ()),
    ({}, ("velocity_ft_s",)),
]


def test_bad_servo_commands_are_refused_and_move_nothing(
    client: TestClient, station: Station
) -> None:
    robotic(client, station)
    before = client.get("/api/v1/state").json()["commanded_deg"]
    for body, words in BAD_BODIES:  # one station for all: each is refused before anything
        assert_problem(client.post("/api/v1/servo", json=body), 422, *words)
        station.controller.run_ticks(5)
    assert client.get("/api/v1/state").json()["commanded_deg"] == before
    assert client.get("/api/v1/state").json()["servo"] is None


def test_a_servo_command_needs_robotic_mode_an_operator_and_free_control(
    client: TestClient, station: Station
) -> None:
    command = {"velocity_ft_s": [0.2, 0.0, 0.0]}
    assert_problem(client.post("/api/v1/servo", json=command), 409, "robotic")
    robotic(client, station)
    with signed_in_client(station, "viewer") as viewer:
        for _ in range(5):
            assert_problem(viewer.post("/api/v1/servo", json=command), 403, "operator")
    station.controller.claim_operator("browser-7")
    assert_problem(client.post("/api/v1/servo", json=command), 409, "browser-7")
    station.controller.run_ticks(20)
    assert client.get("/api/v1/state").json()["servo"] is None
    # Each refusal is recorded, and five of the viewer's for the same reason are one.
    wait_for(lambda: len(servo_records(station)) >= 3)
    refused = [r for r in servo_records(station) if r.outcome == "refused"]
    assert [r.user for r in refused] == ["admin1", "viewer1", "admin1"]
    assert "browser-7" in (refused[-1].reason or "")


def test_the_websocket_jogs_answers_every_message_and_lets_go_when_closed(
    station: Station,
) -> None:
    with signed_in_client(station, "operator") as client:
        robotic(client, station)
        with client.websocket_connect("/api/v1/servo") as socket:
            for _ in range(30):
                socket.send_text(json.dumps({"velocity_ft_s": [0.0, 0.25, 0.0], "frame": "tank"}))
                reply = json.loads(socket.receive_text())
                # The jog, and its state as of the latest tick (none before its first).
                assert reply["jog"] == 1
                assert reply["servo"] is None or reply["servo"]["frame"] == "tank"
                station.controller.run_ticks(1)
            assert reply["servo"]["active"] and reply["servo"]["messages"] == 29
            socket.send_text("not json")
            problem = json.loads(socket.receive_text())
            assert problem["status"] == 422 and "velocity_ft_s" in problem["detail"]
            socket.send_text(json.dumps({"velocity_ft_s": [0.0, 0.25, float("nan")]}))
            assert json.loads(socket.receive_text())["status"] == 422
        # Closed: the station lets go at once (no dead-man wait).
        state = station.controller.run_ticks(2)
        assert state.servo is not None and not state.servo.commanded_ft_s.any()
        state = station.controller.run_for(2.0)
        assert state.servo.ended == "let go" and state.at_rest


def test_the_websocket_refuses_a_viewer_a_foreign_origin_and_an_unknown_page(
    station: Station,
) -> None:
    with (
        signed_in_client(station, "viewer") as viewer,
        pytest.raises(WebSocketDisconnect) as refused,
        viewer.websocket_connect("/api/v1/servo"),
    ):
        pass
    assert refused.value.code == 1008
    with signed_in_client(station, "operator") as client:
        with (
            pytest.raises(WebSocketDisconnect) as foreign,
            client.websocket_connect(
                "/api/v1/servo", headers={"Origin": "https://elsewhere.example"}
            ),
        ):
            pass
        assert foreign.value.code == 1008
        with (
            pytest.raises(WebSocketDisconnect) as page,
            client.websocket_connect("/api/v1/servo?page=" + "a" * 32),
        ):
            pass
        assert page.value.code == 1008


def test_a_revoked_right_refuses_the_next_message_and_lets_go(station: Station) -> None:
    token = token_for(station, "ivo", "operator")
    from app.api.main import create_app

    with TestClient(create_app(station), headers={"Authorization": f"Bearer {token}"}) as client:
        robotic(client, station)
        with client.websocket_connect("/api/v1/servo") as socket:
            for _ in range(10):
                socket.send_text(json.dumps({"velocity_ft_s": [0.3, 0.0, 0.0]}))
                assert "jog" in json.loads(socket.receive_text())
                station.controller.run_ticks(1)
            station.access.set_role("ivo", "viewer")
            socket.send_text(json.dumps({"velocity_ft_s": [0.3, 0.0, 0.0]}))
            problem = json.loads(socket.receive_text())
            assert problem["status"] == 403 and "role changed" in problem["detail"]
            # Let go at once: the very next tick commands no more motion.
            state = station.controller.run_ticks(1)
            assert not state.servo.commanded_ft_s.any()
