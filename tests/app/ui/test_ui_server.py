"""The UI's rules without a browser: one operator, the e-stop from anyone, snapping."""

import contextlib
import io
import socket
import time

import numpy as np
import pytest

from app.settings import load_settings
from app.station import Station
from app.ui import start_ui
from app.ui._server import _Commands, operator_id


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def ui(tmp_path_factory):
    station = Station(load_settings(data=tmp_path_factory.mktemp("ui"), ui=False))
    station.start()
    with contextlib.redirect_stdout(io.StringIO()):
        handle = start_ui(station, port=_free_port())
    yield handle
    with contextlib.redirect_stdout(io.StringIO()):
        handle.stop()
    station.close()


def test_only_the_holder_commands_and_anyone_may_estop(ui):
    controller = ui._controller
    commands = _Commands(ui)
    assert commands.take_control(1) is None
    assert controller.operator == operator_id(1)
    refused = commands.set_mode(2, "teleop")
    assert refused is not None and "holds control" in refused
    assert commands.take_control(2) is not None
    assert controller.state.mode == "stopped" or controller.state.mode != "teleop"
    assert commands.set_mode(1, "teleop") is None
    deadline = time.monotonic() + 15
    while controller.state.mode != "teleop" and time.monotonic() < deadline:
        time.sleep(0.02)
    assert controller.state.mode == "teleop"
    assert commands.estop(2) is None
    deadline = time.monotonic() + 15
    while not controller.state.estopped and time.monotonic() < deadline:
        time.sleep(0.02)
    assert controller.state.estopped
    assert controller.state.mode == "stopped"
    assert commands.release_control(1) is None
    assert controller.operator is None
    deadline = time.monotonic() + 15
    while not controller.state.at_rest and time.monotonic() < deadline:
        time.sleep(0.02)
    controller.reset()


def test_a_target_outside_the_workspace_snaps_to_the_nearest_reachable_point(ui):
    controller = ui._controller
    commands = _Commands(ui)
    assert commands.take_control(3) is None
    assert commands.set_mode(3, "robotic") is None
    outside = np.array([24.5, 0.0, 30.0])  # above the table, just over the TCP
    message = ui._commands_call(3, lambda me: ui._send_target(outside, me))
    assert message is None
    target = controller.state.target_ft
    deadline = time.monotonic() + 15
    while target is None and time.monotonic() < deadline:
        time.sleep(0.02)
        target = controller.state.target_ft
    assert target is not None and not np.allclose(target, outside)
    note = ui._snap_note(target)
    assert note is not None and "outside the workspace" in note
    # The UI thread draws the ghost there, in the snapped colour.
    deadline = time.monotonic() + 15
    while not (ui.scene.ghost.visible and ui.scene._ghost_snapped):
        assert time.monotonic() < deadline, "the ghost was not drawn snapped"
        time.sleep(0.02)
    commands.set_mode(3, "stopped")
    commands.release_control(3)
