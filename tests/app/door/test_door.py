"""The door: the station's port in a process of its own. The e-stop (REST and the UI's
button) and the state answer there, whatever the web tier does, even frozen; slow, idle,
oversized and malformed clients are cut off there, before the web tier sees them."""

from __future__ import annotations

import asyncio
import contextlib
import http.client
import json
import os
import signal
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import msgspec
import pytest
import viser
import websockets
import websockets.asyncio.client
from _station_helpers import Serve, start_serve

LIMITS = {
    "EMMA_DOOR_HEAD_TIMEOUT_S": "1",
    "EMMA_DOOR_BODY_TIMEOUT_S": "2",
    "EMMA_DOOR_IDLE_TIMEOUT_S": "1",
    "EMMA_DOOR_CONNECTIONS_PER_CLIENT": "12",
}


@pytest.fixture(scope="module")
def serve(tmp_path_factory: pytest.TempPathFactory, committed_tables: Path) -> Iterator[Serve]:
    station = start_serve(tmp_path_factory.mktemp("door"), committed_tables, env=LIMITS)
    yield station
    station.process.terminate()
    station.process.wait(30)


def _raw(serve: Serve) -> socket.socket:
    connection = socket.create_connection(("127.0.0.1", serve.port), timeout=10)
    return connection


def _read_all(connection: socket.socket, timeout_s: float = 5.0) -> bytes:
    connection.settimeout(timeout_s)
    chunks = []
    while True:
        try:
            chunk = connection.recv(65536)
        except TimeoutError:
            break
        if not chunk:
            break
        chunks.append(chunk)
    return b"".join(chunks)


@contextmanager
def frozen(serve: Serve) -> Iterator[None]:
    """The web tier stopped (SIGSTOP): it answers nothing until the block ends."""
    os.kill(serve.process.pid, signal.SIGSTOP)
    try:
        yield
    finally:
        os.kill(serve.process.pid, signal.SIGCONT)


def _reset(serve: Serve) -> None:
    """Wait for the arm at rest with no e-stop latched, resetting a latched one. A reset may
    be refused while an e-stop is still being latched (409) or while a restarted controller
    finishes starting (503): it is asked again until it is taken."""

    def settled() -> bool:
        state = serve.http.get("/api/v1/state")
        if state.status_code != 200 or not state.json()["at_rest"]:
            return False
        if not state.json()["estop"]:
            return True
        reset = serve.http.post("/api/v1/reset")
        assert reset.status_code in (200, 409, 503), reset.text
        return False  # the next state says whether it was taken

    serve.wait(settled, "the arm at rest with no e-stop latched", timeout_s=120)


# ---------------------------------------------------------------------- the lanes


def test_the_estop_and_the_state_answer_while_the_web_tier_is_frozen(serve: Serve) -> None:
    _reset(serve)
    token = serve.http.headers["Authorization"]
    with frozen(serve):
        stop = http.client.HTTPConnection("127.0.0.1", serve.port, timeout=10)
        stop.request("POST", "/api/v1/estop", headers={"Content-Length": "0"})
        answer = stop.getresponse()
        body = json.loads(answer.read())
        assert answer.status == 200 and body["estop"] is True
        assert any("REST API" in r for r in body["stop_reasons"])
        read = http.client.HTTPConnection("127.0.0.1", serve.port, timeout=10)
        read.request("GET", "/api/v1/state", headers={"Authorization": token})
        state = read.getresponse()
        assert state.status == 200 and json.loads(state.read())["estop"] is True
        # Without a credential the state is not given (the same rule as the web tier's).
        read.request("GET", "/api/v1/state")
        assert read.getresponse().status == 401
    # The web tier back: it recorded the stop the door passed on.
    serve.wait(
        lambda: any(
            r["kind"] == "estop"
            for r in serve.http.get("/api/v1/audit", params={"kind": "estop"}).json()["records"]
        ),
        "the e-stop recorded",
    )


def _viser_client(serve: Serve, cookie: str) -> Any:
    return websockets.asyncio.client.connect(
        f"ws://127.0.0.1:{serve.port}/",
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        additional_headers={"Cookie": cookie, "Origin": serve.api},
        max_size=None,
    )


def _cookie(serve: Serve, name: str, role: str) -> str:
    from app.access.store import AccessStore
    from app.access.web import Gate
    from app.settings import Settings

    store = AccessStore(serve.data / "station.sqlite3")
    try:
        if store.user(name) is None:
            store.add_user(name, role, None)
        user = store.user(name)
        assert user is not None
        return Gate(Settings(data=serve.data), store).sign_in(user).split(";", 1)[0]
    finally:
        store.close()


CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": [1.0, 0.0, 0.0, 0.0],
    "position": [80.0, 0.0, 30.0],
    "fov": 1.0,
    "near": 0.1,
    "far": 1000.0,
    "image_height": 500,
    "image_width": 800,
    "look_at": [0.0, 0.0, 15.0],
    "up_direction": [0.0, 0.0, 1.0],
}


def _viser_messages(data: bytes) -> Any:
    """A server-to-browser frame of viser: sizes, then zstd-compressed msgpack."""
    import zstandard

    size, compressed = int.from_bytes(data[:8], "little"), int.from_bytes(data[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[16 : 16 + compressed], size)
    return msgspec.msgpack.decode(inner)


def _find_button(message: Any, label: str) -> str | None:
    """The uuid of the GUI button labelled `label` in a decoded viser message."""
    if isinstance(message, dict):
        props = message.get("props")
        if isinstance(props, dict) and props.get("label") == label and "uuid" in message:
            return str(message["uuid"])
        values = message.values()
    elif isinstance(message, list):
        values = message
    else:
        return None
    for value in values:
        found = _find_button(value, label)
        if found is not None:
            return found
    return None


def test_the_ui_estop_button_acts_while_the_web_tier_is_frozen(serve: Serve) -> None:
    _reset(serve)
    cookie = _cookie(serve, "vera", "viewer")

    async def press() -> None:
        async with _viser_client(serve, cookie) as page:
            await page.send(msgspec.msgpack.encode(CAMERA))  # a page reports its camera first
            uuid = None
            deadline = time.monotonic() + 30
            while uuid is None:
                assert time.monotonic() < deadline, "no E-STOP button on the page"
                data = await asyncio.wait_for(page.recv(), 30)
                if isinstance(data, bytes):
                    uuid = _find_button(_viser_messages(data), "E-STOP")
            await asyncio.sleep(0.5)  # the web tier has told the door about the button
            with frozen(serve):
                click = {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": True}}
                await page.send(msgspec.msgpack.encode(click))
                # The door answers the state on its own lane: the stop is there.
                read = http.client.HTTPConnection("127.0.0.1", serve.port, timeout=10)
                headers = {"Authorization": serve.http.headers["Authorization"]}
                for _ in range(100):
                    read.request("GET", "/api/v1/state", headers=headers)
                    if json.loads(read.getresponse().read())["estop"]:
                        break
                    time.sleep(0.02)
                else:
                    pytest.fail("the UI's e-stop did not latch while the web tier was frozen")

    asyncio.run(press())


def test_a_websocket_message_over_the_limit_ends_the_connection(serve: Serve) -> None:
    cookie = _cookie(serve, "vic", "viewer")

    async def send_big() -> None:
        async with _viser_client(serve, cookie) as page:
            await page.send(b"\0" * (2 * 1024 * 1024))
            with pytest.raises(websockets.ConnectionClosed):
                for _ in range(1000):
                    await asyncio.wait_for(page.recv(), 10)

    asyncio.run(send_big())
    assert serve.http.get("/api/v1/health").status_code == 200  # nothing else suffered


# ---------------------------------------------------------------------- slow and idle


def test_a_slow_head_is_cut_off(serve: Serve) -> None:
    connection = _raw(serve)
    connection.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: a")
    started = time.monotonic()
    answer = _read_all(connection)
    assert answer.startswith(b"HTTP/1.1 408") and time.monotonic() - started < 5.0


def test_an_answer_before_the_body_ends_the_connection_cleanly(serve: Serve) -> None:
    """The web tier may answer before a request's body has come (405: DELETE on a PUT
    route): the client gets that answer, whole and alone, and the connection ends, so
    that the rest of the body never reaches the web tier as another request."""
    token = serve.http.headers["Authorization"].encode()
    connection = _raw(serve)
    body = b'{"mode": "teleop"}'
    connection.sendall(
        b"DELETE /api/v1/mode HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: "
        + token
        + b"\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n" % len(body)
    )
    connection.settimeout(10)
    first = connection.recv(65536)  # the answer, before any of the body was sent
    assert first.startswith(b"HTTP/1.1 405"), first
    rest = b""
    with contextlib.suppress(OSError):  # the door may have closed already (a reset, then)
        connection.sendall(body)
        rest = _read_all(connection)
    assert b"HTTP/1.1" not in rest, rest  # no second answer (a 400 for the body, before)
    assert serve.http.get("/api/v1/state").status_code == 200  # the door serves on


def test_a_slow_body_is_cut_off(serve: Serve) -> None:
    connection = _raw(serve)
    connection.sendall(
        b"POST /api/v1/estop HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 100\r\n\r\n0123"
    )
    answer = _read_all(connection)
    # The stop itself went out at once (its head was whole): only the answer is cut short.
    assert answer.startswith(b"HTTP/1.1 408") or b"200 OK" in answer
    _reset(serve)


def _read_response(connection: socket.socket) -> bytes:
    """One whole response (head and Content-Length body) off a kept-alive connection."""
    connection.settimeout(10)
    data = b""
    while b"\r\n\r\n" not in data:
        data += connection.recv(65536)
    head, _, body = data.partition(b"\r\n\r\n")
    length = int(next(line for line in head.split(b"\r\n") if line.lower().startswith(
        b"content-length:")).split(b":")[1])  # fmt: skip
    while len(body) < length:
        body += connection.recv(65536)
    return head + b"\r\n\r\n" + body


def test_an_idle_keep_alive_connection_is_closed(serve: Serve) -> None:
    connection = _raw(serve)
    connection.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
    assert _read_response(connection).startswith(b"HTTP/1.1 200")
    started = time.monotonic()
    assert _read_all(connection) == b"" and time.monotonic() - started < 5.0


def test_too_many_connections_from_one_address_are_refused_but_a_stop_is_not(
    serve: Serve,
) -> None:
    held = [_raw(serve) for _ in range(12)]
    try:
        extra = _raw(serve)
        extra.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        assert _read_all(extra, 2.0).startswith(b"HTTP/1.1 503")
        stop = _raw(serve)
        stop.sendall(
            b"POST /api/v1/estop HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n"
            b"Connection: close\r\n\r\n"
        )
        assert _read_all(stop, 5.0).startswith(b"HTTP/1.1 200")
    finally:
        for connection in held:
            connection.close()
    _reset(serve)


# ---------------------------------------------------------------------- HTTP itself


def test_pipelined_requests_are_answered_in_order_the_stop_in_its_turn(serve: Serve) -> None:
    connection = _raw(serve)
    connection.sendall(
        b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
        b"POST /api/v1/estop HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n"
        b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
    )
    answer = _read_all(connection)
    parts = answer.split(b"HTTP/1.1 ")[1:]
    assert [p[:3] for p in parts] == [b"200", b"200", b"200"], answer[:500]
    assert b'"status"' in parts[0] and b'"estop":true' in parts[1] and b'"status"' in parts[2]
    _reset(serve)


def test_a_whole_pipelined_request_waits_for_its_answer_past_the_body_timeout(
    serve: Serve,
) -> None:
    """The second request came whole while the first was being answered: its body timer
    stops, and a web tier slower than the timeout (2 s here) answers both in order (the
    timer ran on, and cut the second with a 408 ahead of the first's answer)."""
    connection = _raw(serve)
    head = b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n"
    with frozen(serve):
        connection.sendall(head + b"\r\n" + head + b"Connection: close\r\n\r\n")
        time.sleep(3.0)  # the web tier frozen past the door's 2-s body timeout
    answer = _read_all(connection, 30.0)
    parts = answer.split(b"HTTP/1.1 ")[1:]
    assert [p[:3] for p in parts] == [b"200", b"200"], answer[:500]


def test_a_host_that_is_not_one_and_two_hosts_are_refused_at_the_door(serve: Serve) -> None:
    for head in (
        b"GET /api/v1/health HTTP/1.1\r\nHost: localhost:8080@evil.example\r\n\r\n",
        b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nHost: evil.example\r\n\r\n",
    ):
        connection = _raw(serve)
        connection.sendall(head)
        assert _read_all(connection)[:12] in (b"HTTP/1.1 403", b"HTTP/1.1 400")


def test_head_and_chunked_bodies_pass_through(serve: Serve) -> None:
    connection = _raw(serve)
    body = json.dumps({"points_ft": [[25.0, 0.0, 15.0]]}).encode()
    chunks = b"".join(b"%x\r\n%s\r\n" % (len(c), c) for c in (body[:10], body[10:])) + b"0\r\n\r\n"
    token = serve.http.headers["Authorization"].encode()
    connection.sendall(
        b"HEAD /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
        b"POST /api/v1/ik HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: " + token + b"\r\n"
        b"Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n"
        b"Connection: close\r\n\r\n" + chunks
    )
    answer = _read_all(connection, 30.0)
    parts = answer.split(b"HTTP/1.1 ")[1:]
    assert [p[:3] for p in parts] == [b"405", b"200"] or [p[:3] for p in parts][-1] == b"200"
    assert b'"ok":[true]' in parts[-1]


def test_a_forged_client_address_does_not_escape_the_sign_in_back_off(serve: Serve) -> None:
    refused = 0
    client = http.client.HTTPConnection("127.0.0.1", serve.port, timeout=30)
    try:
        for i in range(14):
            client.request(
                "POST",
                "/login",
                body=f"user=mallory{i}&password=nope-nope-nope",
                headers={
                    "Content-Type": "application/x-www-form-urlencoded",
                    "Accept": "application/json",
                    "X-Forwarded-For": f"10.0.0.{i}",
                },
            )
            response = client.getresponse()
            response.read()
            refused += response.status == 429
    finally:
        client.close()
    assert refused >= 3  # the client limit (10 a minute) counts the real address


def test_the_state_of_a_lost_controller_is_not_given_as_current(serve: Serve) -> None:
    """Kill the controller: while it is lost and restarts, `GET /state` answers 503 (from
    the door and the web tier alike), never its last state; it comes back latched."""
    _reset(serve)
    pid = serve.http.get("/api/v1/health").json()["controller"]["pid"]
    os.kill(pid, signal.SIGKILL)
    seen: set[int] = set()
    deadline = time.monotonic() + 120
    came_back = None
    while time.monotonic() < deadline:
        response = serve.http.get("/api/v1/state")
        seen.add(response.status_code)
        if response.status_code == 503:
            assert response.json()["type"].endswith("controller-unavailable")
        elif 503 in seen:
            came_back = response.json()
            break
        time.sleep(0.05)
    assert 503 in seen, "the old state was given while the controller was lost"
    assert came_back is not None and came_back["estop"] is True  # back, latched
    assert "restarted after a loss" in " ".join(came_back["stop_reasons"])
    _reset(serve)
