"""A revoked right is gone at once: rights are checked again on every command, wherever it
comes from, and an open tab or stream whose sign-in changed is told and dropped."""

from __future__ import annotations

import contextlib
import io
import socket
import threading
import time
from collections.abc import Callable, Iterator
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from _station_helpers import token_for
from fastapi.testclient import TestClient

from app.access.roles import Identity
from app.api.main import create_app
from app.settings import Settings
from app.station import Station
from app.ui import start_ui
from app.ui._commands import _Commands, operator_id
from app.ui._server import RIGHTS_PERIOD_S, _Session


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(predicate: Callable[[], bool], what: str, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"{what} did not happen within {timeout_s} s"
        time.sleep(0.02)


@pytest.fixture(scope="module")
def ui(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    settings = Settings(
        data=tmp_path_factory.mktemp("rights"), operator_timeout_s=3.0, eager_workers=False
    )
    station = Station(settings)
    station.start()
    with contextlib.redirect_stdout(io.StringIO()):
        handle = start_ui(station, port=_free_port())
    yield handle
    with contextlib.redirect_stdout(io.StringIO()):
        handle.stop()
    station.close()


class _Page:
    """A connected browser signed in with a real session of the station's store."""

    def __init__(self, ui: Any, client_id: int, name: str, role: str) -> None:
        store = ui._station.access
        if store.user(name) is None:
            store.add_user(name, role, None)
        self.session = store.create_session(name)
        self.told: list[tuple[str, str]] = []
        client = SimpleNamespace(
            client_id=client_id,
            local_storage=SimpleNamespace(get_item=lambda key, timeout=None: None),
        )
        panel = SimpleNamespace(
            refresh=lambda view: None,
            tell=lambda title, text: self.told.append((title, text)),
            say=lambda *a: None,
            audit_text=None,
            previews_every_drag=False,
            estop_uuid="x",
        )
        identity = Identity(name, role, "session", operator_id(client_id), self.session)  # type: ignore[arg-type]
        self.record = _Session(
            client=client,  # type: ignore[arg-type]
            panel=panel,  # type: ignore[arg-type]
            gizmo=SimpleNamespace(position=np.zeros(3)),  # type: ignore[arg-type]
            identity=identity,
        )
        with ui._lock:
            ui._sessions[client_id] = self.record


@pytest.fixture
def page(ui: Any) -> Iterator[Callable[[int, str, str], _Page]]:
    added: list[int] = []

    def make(client_id: int, name: str, role: str = "operator") -> _Page:
        added.append(client_id)
        return _Page(ui, client_id, name, role)

    yield make
    controller = ui._controller
    holder = controller.operator
    if holder is not None:
        controller.operator_disconnected(holder)
    with ui._lock:
        for client_id in added:
            ui._sessions.pop(client_id, None)
    _wait(lambda: controller.state.at_rest, "the arm at rest")


def _dropped(page: _Page) -> None:
    # Checked every RIGHTS_PERIOD_S (0.5 s: "within a second"); the wait here is generous,
    # a loaded machine's threads run late.
    assert RIGHTS_PERIOD_S <= 0.5
    _wait(lambda: page.record.dropped, "the tab dropped")
    assert page.told, "the tab was not told why"


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda store, name: store.remove_user(name), "signed out, has expired or its user"),
        (
            lambda store, name: store.set_role(name, "viewer"),
            "role changed from operator to viewer",
        ),
        (lambda store, name: store.end_sessions(name), "signed out, has expired"),
    ],
    ids=["removed", "downgraded", "signed-out"],
)
def test_an_open_tab_whose_rights_went_cannot_command_and_is_dropped(
    ui: Any, page: Callable[..., _Page], change: Callable[[Any, str], None], words: str
) -> None:
    commands = _Commands(ui)
    controller = ui._controller
    name = f"ana{int(time.monotonic() * 1000) % 100000}"
    tab = page(41, name)
    assert commands.take_control(41) is None
    assert commands.set_mode(41, "teleop") is None
    assert controller.operator == operator_id(41)
    change(ui._station.access, name)
    # The very next command is refused (not the next check of the tab), in words...
    refused = commands.set_mode(41, "stopped")
    assert refused is not None and words in refused, refused
    # ...and the tab is told, loses control (a controlled stop) and goes.
    _dropped(tab)
    _wait(lambda: controller.operator is None, "control released")
    _wait(lambda: controller.state.mode == "stopped", "a controlled stop")
    ui._station.audit.flush()
    kinds = [(r.kind, r.outcome) for r in ui._station.audit.query(limit=20)]
    assert ("rights", "refused") in kinds and ("mode", "refused") in kinds


def test_a_tab_whose_rights_stand_is_left_alone(ui: Any, page: Callable[..., _Page]) -> None:
    tab = page(42, "bob", "viewer")
    time.sleep(3 * RIGHTS_PERIOD_S)
    assert not tab.record.dropped and not tab.told


def test_a_revoked_tokens_stream_ends(station: Station) -> None:
    token = token_for(station, "scada", "viewer")
    [info] = station.access.tokens("scada")
    client = TestClient(create_app(station), headers={"Authorization": f"Bearer {token}"})
    timer = threading.Timer(0.5, station.access.revoke_token, args=(info.id,))
    started = time.monotonic()
    with client:
        timer.start()
        with client.stream("GET", "/api/v1/state/stream") as events:
            for _ in events.iter_lines():
                assert time.monotonic() - started < 5.0, "the stream went on"
        ended = time.monotonic() - started
        assert client.get("/api/v1/state").status_code == 401
    assert 0.5 <= ended < 3.0


def test_a_rest_command_is_checked_against_the_store_not_the_request(station: Station) -> None:
    """A command that runs long after its request was identified (the identity is read at
    the door) is judged by the rights as they stand when it runs."""
    station.access.add_user("eve", "operator", None)
    session = station.access.create_session("eve")
    actor = Identity("eve", "operator", "session", None, session)
    assert station.command(actor, "rest", "speed", "motion", {}, lambda: 1) == 1
    station.access.set_role("eve", "viewer")
    with pytest.raises(Exception, match="role changed from operator to viewer"):
        station.command(actor, "rest", "speed", "motion", {}, lambda: 1)
