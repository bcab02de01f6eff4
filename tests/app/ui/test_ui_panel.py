"""One browser's panel without a browser: its GUI built on a viser server's GUI API, its
buttons clicked by calling their callbacks as viser does."""

import socket
from types import SimpleNamespace
from typing import Any

import pytest
import viser
from _views import make_view

from app.access.roles import Identity
from app.ui._panel import (
    ASK_LABEL,
    TAKE_LABEL,
    OperatorPanel,
    cancel_job_label,
    control_markdown,
)
from app.ui._view import StationView, job_view
from emma import default_model


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class RecordingCommands:
    """The panel's `Commands`, recording each call; every method answers None (done)."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple[Any, ...]]] = []

    def __getattr__(self, name: str) -> Any:
        def record(*args: Any, **kwargs: Any) -> None:
            self.calls.append((name, args))

        return record


@pytest.fixture(scope="module")
def server():
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    yield server
    server.stop()


def _panel(server, client_id: int) -> tuple[OperatorPanel, RecordingCommands, Any]:
    notes: list[tuple[str, str]] = []
    client = SimpleNamespace(
        client_id=client_id,
        gui=server.gui,
        add_notification=lambda title, body, **kw: notes.append((title, body)),
        notes=notes,
    )
    commands = RecordingCommands()
    identity = Identity(f"user{client_id}", "engineer", "session", f"browser-{client_id}")
    panel = OperatorPanel(
        client, default_model(), commands, me=f"browser-{client_id}", identity=identity
    )  # type: ignore[arg-type]
    return panel, commands, client


def _view(**changes: Any) -> StationView:
    return make_view(**changes)


def _click(handle: Any, client: Any) -> None:
    event = viser.GuiEvent(client=client, client_id=client.client_id, target=handle)
    for callback in handle._impl.update_cb:
        callback(event)


RUNNING = job_view("j1", "big", "running", {"nodes_reached": 10, "nodes_total": 40})
QUEUED = job_view("j2", "next", "queued", None)
DONE = job_view("j0", "old", "succeeded", {"nodes_reached": 40, "nodes_total": 40})


def test_each_active_job_has_a_cancel_that_goes_to_the_runner(server):
    panel, commands, client = _panel(server, 1)
    panel.refresh(_view(holder="browser-1", jobs=(RUNNING, QUEUED, DONE)))
    rows = panel.job_rows
    assert set(rows) == {"j1", "j2", "j0"}
    running = rows["j1"]
    assert running.cancel is not None and running.cancel.label == cancel_job_label("big")
    assert not running.cancel.disabled
    assert running.bar is not None and running.bar.value == pytest.approx(25.0)
    assert "running" in running.text.content and "10 of 40 nodes" in running.text.content
    # A finished job is listed with its outcome, without a bar or a cancel.
    assert rows["j0"].cancel is None and rows["j0"].bar is None
    assert "succeeded" in rows["j0"].text.content
    _click(running.cancel, client)
    _click(rows["j2"].cancel, client)
    assert commands.calls == [("cancel_job", (1, "j1")), ("cancel_job", (1, "j2"))]


def test_a_cancel_is_shown_until_the_job_ends(server):
    panel, _, _ = _panel(server, 1)
    panel.refresh(_view(holder="browser-1", jobs=(RUNNING,)))
    cancelling = job_view(
        "j1", "big", "running", {"nodes_reached": 12, "nodes_total": 40}, cancel_requested=True
    )
    panel.refresh(_view(holder="browser-1", jobs=(cancelling,)))
    row = panel.job_rows["j1"]
    assert row.text.content.startswith("`big`: cancelling")
    assert row.cancel is not None and row.cancel.disabled
    cancelled = job_view("j1", "big", "cancelled", {"nodes_reached": 12, "nodes_total": 40})
    panel.refresh(_view(holder="browser-1", jobs=(cancelled,)))
    assert row.text.content.startswith("`big`: cancelled")
    assert row.cancel is None and row.bar is None
    panel.refresh(_view(holder="browser-1", jobs=()))
    assert panel.job_rows == {}


def test_a_watchers_cancel_is_disabled(server):
    panel, _, _ = _panel(server, 2)
    panel.refresh(_view(holder="browser-1", jobs=(RUNNING,)))
    cancel = panel.job_rows["j1"].cancel
    assert cancel is not None and cancel.disabled


def test_the_holder_sees_who_asks_and_can_release_or_decline(server):
    holder, commands, client = _panel(server, 1)
    view = _view(holder="browser-1", asking=("browser-2",))
    holder.refresh(view)
    assert "`browser-2` asks for control" in holder.control_text.content
    assert holder.release.visible and holder.decline.visible and not holder.take.visible
    _click(holder.release, client)
    _click(holder.decline, client)
    assert commands.calls == [("release_control", (1,)), ("decline_requests", (1,))]
    holder.refresh(_view(holder="browser-1"))
    assert not holder.decline.visible


def test_a_watcher_asks_for_control_and_may_withdraw(server):
    watcher, commands, client = _panel(server, 2)
    watcher.refresh(_view(holder=None))
    assert watcher.take.visible and watcher.take.label == TAKE_LABEL
    watcher.refresh(_view(holder="browser-1"))
    assert watcher.take.visible and watcher.take.label == ASK_LABEL
    assert watcher.mode.disabled and watcher.speed.disabled
    _click(watcher.take, client)
    watcher.refresh(_view(holder="browser-1", asking=("browser-2",)))
    assert not watcher.take.visible and watcher.withdraw.visible
    assert "You asked `browser-1`" in watcher.control_text.content
    _click(watcher.withdraw, client)
    assert commands.calls == [("take_control", (2,)), ("withdraw_request", (2,))]


def test_control_words_for_each_side():
    view = _view(holder="browser-1", asking=("browser-2", "browser-3"))
    assert "hands it to `browser-2`" in control_markdown(view, "browser-1")
    assert "You asked" in control_markdown(view, "browser-3")
    assert "ask for it" in control_markdown(view, "browser-4")
    assert "Nobody holds control" in control_markdown(_view(), "browser-4")


def test_reset_clears_an_estop_or_a_fault_for_the_holder_only(server):
    holder, commands, client = _panel(server, 1)
    watcher, _, _ = _panel(server, 2)
    holder.refresh(_view(holder="browser-1"))
    assert holder.reset.disabled  # nothing to reset
    for latched in (dict(estopped=True), dict(fault="following error on stage1_pitch")):
        view = _view(holder="browser-1", **latched)
        holder.refresh(view)
        watcher.refresh(view)
        assert not holder.reset.disabled, latched
        assert watcher.reset.disabled, latched
    _click(holder.reset, client)
    assert commands.calls == [("reset", (1,))]


def test_a_lost_controller_turns_the_banner_and_the_arm_red():
    from app.control.port import ControllerHealth
    from app.ui._adapters import controller_lost
    from app.ui._panel import _status_html

    running = ControllerHealth("running", "process", 7, 0, None, 0.5)
    assert controller_lost(running) is None
    lost = ControllerHealth("restarting", "process", 8, 1, "the controller process exited", 0.5)
    why = controller_lost(lost)
    view = _view(controller_lost=why, estopped=True)
    html = _status_html(view, is_holder=True)
    assert "CONTROLLER LOST: the controller process exited; it restarts stopped" in html
    assert "#c62828" in html and view.arm_status == "stopped"


def test_a_target_beyond_the_trained_cells_shows_in_the_readouts_not_as_a_limit():
    from app.ui._panel import _readout_markdown, _status_html

    note = "0.60 ft beyond the table's trained cells (extrapolated: more joint motion)"
    view = _view(mode="robotic", edge_note=note)
    assert f"Reach: {note}" in _readout_markdown(view)
    # The banner stays green: the arm is not limited by it.
    assert "#2e7d32" in _status_html(view, is_holder=True) and view.arm_status == "ok"
    assert "Reach:" not in _readout_markdown(_view(mode="robotic"))


def test_a_viewers_panel_keeps_every_command_disabled_but_the_estop(server):
    client = SimpleNamespace(client_id=7, gui=server.gui, add_notification=lambda *a, **k: None)
    viewer = Identity("vic", "viewer", "session", "browser-7")
    panel = OperatorPanel(
        client, default_model(), RecordingCommands(), me="browser-7", identity=viewer
    )  # type: ignore[arg-type]
    panel.refresh(_view(holder="browser-7"))  # even were it to hold control
    assert panel.take.disabled and not panel.estop.disabled
    assert panel.train.disabled and panel.activate.disabled
    assert "Signed in as **vic** (viewer): you may watch and press E-STOP" in panel.who.content


def test_engineers_see_the_latest_audit_records_and_operators_do_not(server, tmp_path):
    from app.access.audit import AuditTrail
    from app.ui._panel import audit_markdown

    trail = AuditTrail(tmp_path)
    ana = Identity("ana", "operator", "session", "browser-1")
    trail.record("mode", ana, "ui", {"mode": "teleop"})
    trail.record("reset", ana, "rest", outcome="refused", reason="the arm is still stopping")
    trail.flush()
    text = audit_markdown(trail.query(limit=8))
    first, second = text.split("  \n")
    assert "ana (operator), rest: **reset** — refused: the arm is still stopping" in first
    assert "**mode** — accepted" in second
    trail.close()
    engineer, _, _ = _panel(server, 8)
    engineer.show_audit(text)
    assert engineer.audit_text.content == text
    client = SimpleNamespace(client_id=9, gui=server.gui, add_notification=lambda *a, **k: None)
    operator = OperatorPanel(
        client, default_model(), RecordingCommands(), me="browser-9", identity=ana
    )  # type: ignore[arg-type]
    assert operator.audit_text is None
    operator.show_audit(text)  # nothing to draw it in: no error
