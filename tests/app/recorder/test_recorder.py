"""The flight recorder: every published state, in order, bit for bit; files rotated and
kept under the cap (the oldest removed, nothing else); a killed recorder's file readable up
to its last chunk; a recorder that falls behind says how many states it lost."""

from __future__ import annotations

import math
import os
import pickle
import signal
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from foxglove import messages as fox
from test_codec import assert_same

from app.control.board import StateBoard
from app.recorder.channels import (
    AUDIT,
    CHANNELS,
    COMMANDED,
    LOG,
    MEASURED,
    SCENE,
    STATE,
    TF,
    WORLD,
)
from app.recorder.files import RecordingFiles, recordings
from app.recorder.process import Recorder, RecorderConfig, RecorderProcess
from app.recorder.read import about, cut, messages, states
from emma import default_model
from emma.control.clock import FakeClock
from emma.control.controller import Controller
from emma.control.state import ControllerState

MODEL = default_model()


def _run(controller: Controller, ring: StateBoard, ticks: int) -> list[ControllerState]:
    out = []
    for _ in range(ticks):
        state = controller.run_ticks(1)
        ring.publish(pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))
        out.append(state)
    return out


def _session(ring: StateBoard, recorder: Recorder | None = None) -> list[ControllerState]:
    """Teleop, an e-stop and a command refused under it, recorded as it goes."""
    controller = Controller(MODEL, None, clock=FakeClock())
    published = _run(controller, ring, 3)
    controller.set_mode("teleop")
    targets = controller.state.q11_commanded.copy()
    targets[1] += math.radians(2.0)
    controller.set_joint_targets(targets)
    published += _run(controller, ring, 20)
    if recorder is not None:
        recorder.poll()
    controller.estop("the test's e-stop")
    published += _run(controller, ring, 5)
    with pytest.raises(Exception, match="e-stop"):
        controller.set_mode("teleop")
    published += _run(controller, ring, 2)
    return published


def _files(folder: Path, **options: float) -> RecordingFiles:
    settings = {"max_bytes": 1e10, "file_bytes": 1e8, "file_seconds": 3600.0, **options}
    return RecordingFiles(folder, CHANNELS, boundary=STATE, **settings)  # type: ignore[arg-type]


def test_a_recorded_session_reads_back_as_the_very_states_published(tmp_path: Path) -> None:
    ring = StateBoard.create_ring()
    files = _files(tmp_path)
    recorder = Recorder(ring, MODEL, 1.8e9, files=files)
    published = _session(ring, recorder)
    recorder.poll()
    files.close()
    (path,) = recordings(tmp_path)
    got = list(states(path))
    assert len(got) == len(published) == recorder.recorded and recorder.lost == 0
    for (log_time, state), sent in zip(got, published, strict=True):
        assert_same(state, sent)
        assert log_time == round((sent.time_s + 1.8e9) * 1e9)
    summary = about(path)
    assert summary.complete and summary.states == len(published)


def test_the_joints_and_the_log_are_foxglove_messages_in_order(tmp_path: Path) -> None:
    ring = StateBoard.create_ring()
    files = _files(tmp_path)
    recorder = Recorder(ring, MODEL, 0.0, files=files)
    published = _session(ring)
    recorder.poll()
    files.close()
    (path,) = recordings(tmp_path)
    read = messages(path)
    topics, logs = [], []
    for topic, _, data in read:
        topics.append(topic)
        if topic == LOG:
            logs.append(data)
    assert read.complete
    schemas = {
        read.channels[k].topic: read.schemas[c.schema_id].name for k, c in read.channels.items()
    }
    # Foxglove's well-known schemas by the names foxglove-sdk gives them.
    assert schemas == {
        STATE: "emma.ControllerState",
        MEASURED: fox.JointStates.get_schema().name,
        COMMANDED: fox.JointStates.get_schema().name,
        LOG: fox.Log.get_schema().name,
        TF: fox.FrameTransforms.get_schema().name,
        SCENE: fox.SceneUpdate.get_schema().name,
        WORLD: "emma.World",
        AUDIT: "emma.AuditRecord",
    }
    assert schemas[TF] == "foxglove.FrameTransforms" and schemas[SCENE] == "foxglove.SceneUpdate"
    assert topics.count(MEASURED) == topics.count(STATE) == len(published)
    texts = b"\n".join(logs)
    assert b"E-STOP latched" in texts and b"mode teleop" in texts
    assert b"stop: e-stop (the test's e-stop)" in texts
    # The order of things: the e-stop's log comes after the state that first latched it.
    first_latched = next(k for k, s in enumerate(published) if s.estopped)
    state_index = [k for k, t in enumerate(topics) if t == STATE]
    log_at = topics.index(LOG, state_index[first_latched])
    assert state_index[first_latched] < log_at < state_index[first_latched + 1]


def test_files_rotate_and_the_cap_removes_the_oldest_and_nothing_else(tmp_path: Path) -> None:
    ring = StateBoard.create_ring()
    (tmp_path / "notes.txt").write_text("an engineer's file")
    files = _files(tmp_path, max_bytes=60_000, file_bytes=20_000, file_seconds=3600.0)
    files.chunk_bytes = 4_000
    recorder = Recorder(ring, MODEL, 0.0, files=files)
    controller = Controller(MODEL, None, clock=FakeClock())
    for _ in range(12):
        _run(controller, ring, 40)
        recorder.poll()
    files.close()
    kept = recordings(tmp_path)
    assert files.removed and len(kept) >= 2
    assert all(not p.exists() for p in files.removed)
    assert files.removed == sorted(files.removed) and max(files.removed) < min(kept)
    assert sum(p.stat().st_size for p in kept) <= 60_000 + 20_000
    assert (tmp_path / "notes.txt").exists()
    # Each file is whole in itself, and together they hold the newest states in order.
    ticks = [s.tick for p in kept for _, s in states(p)]
    assert ticks == list(range(ticks[0], 12 * 40 + 1))


def test_a_file_rotates_by_age_too(tmp_path: Path) -> None:
    now = [0.0]
    files = RecordingFiles(
        tmp_path, CHANNELS, max_bytes=10**10, file_bytes=10**8, file_seconds=60.0,
        clock=lambda: now[0],
    )  # fmt: skip
    ring = StateBoard.create_ring()
    recorder = Recorder(ring, MODEL, 0.0, files=files)
    controller = Controller(MODEL, None, clock=FakeClock())
    _run(controller, ring, 3)
    recorder.poll()
    now[0] = 61.0
    _run(controller, ring, 3)
    recorder.poll()
    files.close()
    assert [len(list(states(p))) for p in recordings(tmp_path)] == [3, 3]


def test_a_recorder_that_falls_behind_the_ring_says_how_many_it_lost(tmp_path: Path) -> None:
    ring = StateBoard.create(slots=8, slot_bytes=64 * 1024)
    files = _files(tmp_path)
    recorder = Recorder(ring, MODEL, 0.0, files=files)
    controller = Controller(MODEL, None, clock=FakeClock())
    _run(controller, ring, 20)  # 20 published, 8 slots: the 13 oldest are gone
    recorder.poll()
    files.close()
    (path,) = recordings(tmp_path)
    got = [s.tick for _, s in states(path)]
    assert recorder.lost == 20 - len(got) and got == list(range(21 - len(got), 21))
    assert len(got) >= 6
    logs = [fox_text(d) for t, _, d in messages(path) if t == LOG]
    assert any(f"{recorder.lost} states not recorded" in text for text in logs)


def fox_text(data: bytes) -> str:
    return data.decode("utf-8", errors="replace")


def test_a_killed_recorder_leaves_a_file_readable_to_its_last_chunk(tmp_path: Path) -> None:
    ring = StateBoard.create_ring()
    process = RecorderProcess(
        RecorderConfig(
            ring.memory, MODEL, tmp_path, max_bytes=10**10, file_bytes=10**9,
            file_seconds=3600.0, chunk_bytes=32_000,
        )
    )  # fmt: skip
    process.start()
    controller = Controller(MODEL, None, clock=FakeClock())
    published: list[ControllerState] = []
    deadline = time.monotonic() + 60.0
    # States at about the recorder's pace, until its file holds a few chunks.
    while time.monotonic() < deadline and len(published) < 20_000:
        published += _run(controller, ring, 10)
        time.sleep(0.02)
        kept = recordings(tmp_path)
        if kept and kept[0].stat().st_size > 20_000:
            break
    assert process.pid is not None
    os.kill(process.pid, signal.SIGKILL)
    process.stop(timeout_s=5.0)
    (path,) = recordings(tmp_path)
    read = list(states(path))
    summary = about(path)
    assert not summary.complete and summary.states == len(read) > 0
    first = read[0][1].tick - published[0].tick
    for (_, state), sent in zip(read, published[first:], strict=False):
        assert_same(state, sent)


def test_a_window_cut_holds_exactly_the_messages_inside_it(tmp_path: Path) -> None:
    ring = StateBoard.create_ring()
    files = _files(tmp_path / "recordings")
    recorder = Recorder(ring, MODEL, 1.8e9, files=files)
    _session(ring, recorder)
    recorder.poll()
    files.close()
    (path,) = recordings(tmp_path / "recordings")
    times = sorted({t for _, t, _ in messages(path)})
    since, until = times[5], times[15]
    n = cut([path], since, until, tmp_path / "incident.mcap")
    inside = [(t, at, d) for t, at, d in messages(path) if since <= at <= until]
    assert n == len(inside) and list(messages(tmp_path / "incident.mcap")) == inside
    assert all(since <= at <= until for at, _ in states(tmp_path / "incident.mcap"))
    with pytest.raises(FileExistsError):
        cut([path], since, until, tmp_path / "incident.mcap")


def test_a_recorder_that_dies_is_started_again_and_records_on(tmp_path: Path) -> None:
    ring = StateBoard.create_ring()
    process = RecorderProcess(
        RecorderConfig(
            ring.memory, MODEL, tmp_path, max_bytes=10**10, file_bytes=10**9,
            file_seconds=3600.0, chunk_bytes=4_000,
        )
    )  # fmt: skip
    process.start()
    controller = Controller(MODEL, None, clock=FakeClock())
    try:
        _run(controller, ring, 50)
        _wait(lambda: bool(recordings(tmp_path)), "the first file")
        first_pid = process.pid
        assert first_pid is not None
        os.kill(first_pid, signal.SIGKILL)
        _wait(lambda: process.restarts == 1 and process.alive, "the recorder started again")
        assert process.pid != first_pid and process.problem is None
        _run(controller, ring, 50)
        _wait(lambda: len(recordings(tmp_path)) == 2, "a second file")
    finally:
        process.stop(timeout_s=10.0)
    first, second = recordings(tmp_path)
    assert not about(first).complete and about(second).complete
    after = [s.tick for _, s in states(second)]
    assert after == list(range(after[0], 101)) and after[0] > 50  # on from where it came back


def _wait(predicate: Callable[[], bool], what: str, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"waited {timeout_s:g} s for {what}")
        time.sleep(0.02)
