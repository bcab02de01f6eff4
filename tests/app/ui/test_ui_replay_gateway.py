"""A recording's replay behind the station's one port (`/replay/<name>`): an engineer's
page titled as a replay and its websocket passed to the replay's own process (and closed
once its sender's role no longer allows recordings); a viewer or
an operator refused, a browser without a session sent to sign in, a name that is not a
recording's or one not in the folder refused before any process starts, a foreign Origin
refused on the websocket, and the fifth replay at once refused with a page that says so."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import viser
from _station_helpers import token_for
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.api.main import create_app
from app.station import Station
from app.ui._admission import RIGHTS_CLOSE_CODE

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "replay"))
from _recordings import record_session  # the replay tests' own recordings

PROTOCOL = f"viser-v{viser.__version__}"
MISSING = "emma-20270115T080000.000Z.mcap"


@pytest.fixture
def recorded(station: Station, tmp_path: Path) -> str:
    """A recorded session in the station's recordings folder: its name."""
    session = record_session(tmp_path / "session")
    folder = station.settings.recordings_dir
    folder.mkdir(parents=True, exist_ok=True)
    (folder / session.path.name).write_bytes(session.path.read_bytes())
    return session.path.name


def _client(station: Station, role: str) -> TestClient:
    token = token_for(station, f"{role}-1", role)
    return TestClient(create_app(station), headers={"Authorization": f"Bearer {token}"})


@pytest.fixture
def engineer(station: Station) -> Iterator[TestClient]:
    with _client(station, "engineer") as client:
        yield client


def test_an_engineer_opens_the_replay_page_and_its_websocket_reaches_the_replay(
    station: Station, engineer: TestClient, recorded: str
) -> None:
    page = engineer.get(f"/replay/{recorded}")
    assert page.status_code == 200, page.text
    assert f"<title>REPLAY (not live): {recorded} — EMMA station</title>" in page.text
    (replay,) = station.replays.running()
    assert replay.name == recorded and replay.running
    assert engineer.get(f"/replay/{recorded}").status_code == 200
    assert station.replays.running() == [replay]  # the same browser's: reused
    with engineer.websocket_connect(f"/replay/{recorded}", subprotocols=[PROTOCOL]) as socket:
        assert socket.accepted_subprotocol == PROTOCOL
        assert socket.receive_bytes()  # viser's frames (compressed msgpack), unchanged
        assert replay.sockets == 1
    assert replay.sockets == 0
    # A role lowered meanwhile: the page's websocket is closed within a second or so.
    with engineer.websocket_connect(f"/replay/{recorded}", subprotocols=[PROTOCOL]) as socket:
        socket.receive_bytes()
        station.access.set_role("engineer-1", "operator")
        with pytest.raises(WebSocketDisconnect) as dropped:
            while True:
                socket.receive_bytes()
        assert dropped.value.code == RIGHTS_CLOSE_CODE
        assert "role changed from engineer to operator" in dropped.value.reason
    station.close()
    assert not replay.running and station.replays.running() == []


@pytest.mark.parametrize("role", ["viewer", "operator"])
def test_a_viewer_or_an_operator_is_refused_the_replay(
    station: Station, recorded: str, role: str
) -> None:
    with _client(station, role) as client:
        page = client.get(f"/replay/{recorded}")
        assert page.status_code == 403
        assert "reading the flight recordings needs the role engineer or higher" in page.text
        with pytest.raises(WebSocketDisconnect) as refused:
            client.websocket_connect(f"/replay/{recorded}", subprotocols=[PROTOCOL]).__enter__()
        assert refused.value.code == 1008
    assert station.replays.running() == []


def test_a_browser_without_a_session_is_sent_to_sign_in_first(station: Station) -> None:
    with TestClient(create_app(station)) as client:
        page = client.get(f"/replay/{MISSING}", follow_redirects=False)
        assert page.status_code == 303
        assert page.headers["location"] == f"/login?next=%2Freplay%2F{MISSING}"
        with pytest.raises(WebSocketDisconnect) as refused:
            client.websocket_connect(f"/replay/{MISSING}").__enter__()
        assert refused.value.code == 1008


def test_an_unknown_recording_is_not_found_and_a_name_that_is_not_one_is_refused(
    station: Station, engineer: TestClient
) -> None:
    missing = engineer.get(f"/replay/{MISSING}")
    assert missing.status_code == 404 and f"no recording {MISSING}" in missing.text
    for name in ("notes.txt", "..%2Fstation.sqlite3", "emma-x.mcap", ""):
        page = engineer.get(f"/replay/{name}")
        assert page.status_code == 422, name
        assert "is not a recording&#x27;s name" in page.text, name
    with pytest.raises(WebSocketDisconnect) as refused:
        engineer.websocket_connect("/replay/..%2Fstation.sqlite3").__enter__()
    assert refused.value.code == 1008
    assert station.replays.running() == []


def test_a_websocket_from_another_site_is_refused(
    station: Station, engineer: TestClient, recorded: str
) -> None:
    with pytest.raises(WebSocketDisconnect) as refused:
        engineer.websocket_connect(
            f"/replay/{recorded}", headers={"origin": "http://evil.example"}
        ).__enter__()
    assert refused.value.code == 1008 and "another site" in refused.value.reason
    assert station.replays.running() == []


def test_a_replay_past_the_limit_gets_a_page_that_says_so(
    station: Station, engineer: TestClient, recorded: str
) -> None:
    station.replays.limit = 0
    page = engineer.get(f"/replay/{recorded}")
    assert page.status_code == 503 and page.headers["retry-after"] == "60"
    assert "<h1>Too many replays</h1>" in page.text and "0 replays at once" in page.text
    with pytest.raises(WebSocketDisconnect) as refused:
        engineer.websocket_connect(f"/replay/{recorded}").__enter__()
    assert refused.value.code == 1013
