"""The replay's viser app in this process, on a recorded session: it draws the first state
and the world as recorded, and its timeline (the panel's buttons pressed as viser calls
them) steps, jumps, seeks and plays through the states; a world edited mid-recording is
redrawn; a port in use is refused, named."""

from __future__ import annotations

import math
import socket
import time
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import pytest
import viser
from _recordings import Session, record_session

from app.replay import PortInUseError, Recording, ReplayApp, open_recording
from app.replay._panel import BANNER, NEXT, PREVIOUS, STEP_BACK, STEP_FORWARD
from emma.arm.spec import JOINT_NAMES


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Session:
    return record_session(tmp_path_factory.mktemp("session"))


@pytest.fixture
def recording(session: Session) -> Iterator[Recording]:
    with open_recording(session.path) as opened:
        yield opened


@pytest.fixture
def app(recording: Recording) -> Iterator[ReplayApp]:
    """A replay without its playback thread: each seek draws at once."""
    replay = ReplayApp(recording, port=_free_port(), start=False)
    yield replay
    replay.stop()


BROWSER = SimpleNamespace(client_id=7)


def _press(handle: Any, value: Any = None) -> None:
    """What viser does when a browser presses `handle` (or picks `value` in it)."""
    if value is not None:
        handle._impl.value = value
    event = viser.GuiEvent(client=BROWSER, client_id=BROWSER.client_id, target=handle)
    for callback in handle._impl.update_cb:
        callback(event)


def _tick(app: ReplayApp) -> int:
    line = next(r for r in app.panel.readout.content.split("  \n") if r.startswith("**Tick**"))
    return int(line.split()[1])


def test_a_replay_opens_on_the_first_state_in_the_world_recorded(
    app: ReplayApp, session: Session
) -> None:
    assert app.shown == 0 and _tick(app) == session.published[0].tick
    assert BANNER in app.panel.banner.content and session.path.name in app.panel.banner.content
    assert "STOPPED" in app.panel.status.content
    first = app.recording.worlds[0].world
    assert len(app.scene._contents) == len(first.objects) + (first.waste is not None)
    assert "**World** example-tank (revision 1)" in app.panel.readout.content
    lines = app.panel.joints.content.split("\n")
    assert len(lines) == 22  # a head, a rule, the 20 joints
    q = session.published[0].q_measured
    assert lines[3] == f"| {JOINT_NAMES[1]} | {math.degrees(q[1]):.2f} | {math.degrees(q[1]):.2f} |"


def test_the_step_buttons_show_the_next_and_the_previous_state(
    app: ReplayApp, session: Session
) -> None:
    _press(app.panel.step, STEP_FORWARD)
    assert app.shown == 1 and _tick(app) == session.published[1].tick
    _press(app.panel.step, STEP_FORWARD)
    _press(app.panel.step, STEP_FORWARD)
    assert _tick(app) == session.published[3].tick
    _press(app.panel.step, STEP_BACK)
    assert app.shown == 2
    app.seek(app.recording.start_ns)
    _press(app.panel.step, STEP_BACK)  # no state before the first
    assert app.shown == 0
    app.seek(app.recording.end_ns)
    _press(app.panel.step, STEP_FORWARD)
    assert app.shown == len(app.recording) - 1


def test_the_jump_buttons_go_to_the_e_stop_and_to_each_command(app: ReplayApp) -> None:
    _press(app.panel.jumps["Stop or e-stop"], NEXT)
    state = app.recording.state(app.shown or 0)
    assert state.estopped and not app.recording.state((app.shown or 0) - 1).estopped
    assert "E-STOP LATCHED" in app.panel.status.content
    assert "**Stops** e-stop (the operator's e-stop)" in app.panel.readout.content
    assert "**Last event** 0.00 s before: " in app.panel.readout.content
    _press(app.panel.jumps["Stop or e-stop"], NEXT)  # none after: stays
    assert app.recording.state(app.shown or 0).estopped
    assert not app.jump(("fault",), forward=True)

    app.seek(app.recording.start_ns)
    kinds = []
    for _ in range(4):
        _press(app.panel.jumps["Command"], NEXT)
        entry = app.recording.audit_around(app.playhead.time_ns, 1)[0]
        assert entry.time_ns == app.playhead.time_ns
        kinds.append(entry.record.kind)
        assert f"`0.00 s before` ana (operator), ui: {entry.record.kind}" in app.panel.audit.content
    assert kinds == ["mode", "joints", "estop", "mode"]
    assert "refused: the e-stop is latched" in app.panel.audit.content
    _press(app.panel.jumps["Command"], PREVIOUS)
    assert app.playhead.time_ns == app.recording.audit[2].time_ns


def test_the_time_slider_seeks_and_the_arm_is_drawn_as_recorded(
    app: ReplayApp, session: Session
) -> None:
    _press(app.panel.time, 0.6)
    k = app.recording.index_at(app.recording.start_ns + 600_000_000)
    assert app.shown == k and _tick(app) == session.published[k].tick
    # The drawn arm is the recorded measured arm (its first link frames' pose).
    frames = app.scene.arm._frames
    expected = app.recording.state(k).q_measured
    pose = app.scene._model.link_frames(expected)
    assert abs(frames[3].position - pose[3, :3, 3]).max() < 1e-9


def test_a_world_edited_mid_recording_is_redrawn(app: ReplayApp) -> None:
    first, edited = app.recording.worlds
    count = len(first.world.objects) + (first.world.waste is not None)
    app.seek(edited.time_ns - 1)
    assert len(app.scene._contents) == count
    app.seek(edited.time_ns)
    assert len(app.scene._contents) == count - 1
    assert "(revision 2)" in app.panel.readout.content
    app.seek(app.recording.start_ns)
    assert len(app.scene._contents) == count


def test_playing_goes_through_the_states_to_the_end_at_the_speed_chosen(
    recording: Recording,
) -> None:
    app = ReplayApp(recording, port=_free_port())
    try:
        _press(app.panel.speed, "10×")
        assert app.playhead.speed == 10.0
        _press(app.panel.play)
        assert app.playhead.playing
        deadline = time.monotonic() + 10.0
        while app.playhead.playing and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(0.2)  # the last frame drawn
        # 1.7 s of recording at 10x: drawn at up to 60 frames a second, states skipped.
        assert not app.playhead.playing and app.shown == len(recording) - 1
        assert 2 <= app.frames <= len(recording)
        assert _tick(app) == recording.state(len(recording) - 1).tick
        assert app.panel.play.visible and not app.panel.pause.visible
        _press(app.panel.play)  # from the start again
        time.sleep(0.05)
        _press(app.panel.pause)
        assert not app.playhead.playing and app.playhead.time_ns < recording.end_ns
    finally:
        app.stop()


def test_a_port_in_use_is_refused_naming_it(recording: Recording) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(PortInUseError, match=f"port {port} is in use: choose another"):
            ReplayApp(recording, port=port)
