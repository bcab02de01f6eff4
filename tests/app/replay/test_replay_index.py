"""A recording's index for replay: the time of every state, event, audit record and world;
the state at a time bit for bit as published; seeks through a long file by its index; a
killed recorder's file opened to its last whole chunk; and what is not a recording."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest
from _recordings import Session, assert_same, record_session, write_long_recording
from foxglove import messages as fox

from app.recorder.channels import AUDIT, CHANNELS, LOG, STATE, WORLD, log_message
from app.recorder.files import RecordingFiles
from app.recorder.process import audit_time_ns
from app.recorder.read import messages, states
from app.replay import NoStatesError, NotARecordingError, Recording, open_recording
from app.replay._indexed import CHUNKS_KEPT
from app.replay.index import log_text


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Session:
    return record_session(tmp_path_factory.mktemp("session"))


@pytest.fixture
def recording(session: Session) -> Recording:
    with open_recording(session.path) as opened:
        yield opened


def test_the_index_has_every_states_time_in_order(session: Session, recording: Recording) -> None:
    recorded = [at for at, _ in states(session.path)]
    assert recording.complete and len(recording) == len(session.published) == 80
    assert recording.times_ns.tolist() == recorded
    assert recording.start_ns == recorded[0] and recording.end_ns == recorded[-1]
    assert np.all(np.diff(recording.times_ns) > 0) and not recording.times_ns.flags.writeable


def test_every_state_reads_back_bit_for_bit_at_its_time(
    session: Session, recording: Recording
) -> None:
    times = recording.times_ns
    for k, sent in enumerate(session.published):
        assert_same(recording.state(k), sent)
        assert_same(recording.state_at(int(times[k])), sent)
        # Between two states, the earlier one is what held.
        if k + 1 < len(times):
            assert recording.index_at(int(times[k + 1]) - 1) == k
    assert recording.index_at(recording.start_ns - 10**9) == 0
    assert recording.index_at(recording.end_ns + 10**9) == len(recording) - 1
    with pytest.raises(IndexError):
        recording.state(len(recording))


def test_the_events_are_the_logs_lines_and_the_audit_records(
    session: Session, recording: Recording
) -> None:
    logged = [(at, log_text(data)) for topic, at, data in messages(session.path) if topic == LOG]
    audited = [json.loads(d) for t, _, d in messages(session.path) if t == AUDIT]
    kinds = [e.kind for e in recording.events]
    assert kinds.count("command") == len(audited) == 4
    assert sorted((e.time_ns, e.text) for e in recording.events if e.kind != "command") == sorted(
        logged
    )
    estop = next(e for e in recording.events if e.kind == "estop")
    assert estop.text == "E-STOP latched"
    stop = next(e for e in recording.events if e.kind == "stop")
    assert stop.text == "stop: e-stop (the operator's e-stop)" and stop.time_ns == estop.time_ns
    # The state logged with the e-stop's line is the first one latched.
    first = recording.index_at(estop.time_ns)
    assert recording.state(first).estopped and not recording.state(first - 1).estopped
    assert [e.time_ns for e in recording.events] == sorted(e.time_ns for e in recording.events)


def test_next_and_previous_event_go_from_one_to_the_next_of_their_kinds(
    recording: Recording,
) -> None:
    commands = [e for e in recording.events if e.kind == "command"]
    t = recording.start_ns
    found = []
    while (event := recording.next_event(t, ("command",))) is not None:
        found.append(event)
        t = event.time_ns
    assert found == commands
    t = recording.end_ns
    back = []
    while (event := recording.previous_event(t, ("command",))) is not None:
        back.append(event)
        t = event.time_ns
    assert back == commands[::-1]
    # The e-stop and its stop share a time: one jump passes both.
    estop = recording.next_event(recording.start_ns, ("estop", "stop"))
    assert estop is not None and recording.next_event(estop.time_ns, ("estop", "stop")) is None
    assert recording.next_event(recording.start_ns, ("fault",)) is None


def test_the_audit_records_with_their_times_and_those_around_a_time(
    session: Session, recording: Recording
) -> None:
    audit = recording.audit
    assert [a.record.kind for a in audit] == ["mode", "joints", "estop", "mode"]
    assert [a.record.outcome for a in audit] == ["accepted"] * 3 + ["refused"]
    assert audit[0].record.user == "ana" and audit[3].record.reason == "the e-stop is latched"
    assert all(a.time_ns == audit_time_ns(a.record) for a in audit)
    # Each command's record comes before the state that shows it done.
    estop = recording.index_at(audit[2].time_ns)
    assert not recording.state(estop).estopped and recording.state(estop + 1).estopped
    assert recording.audit_around(audit[2].time_ns, 2) == list(audit[1:3])
    assert recording.audit_around(audit[2].time_ns, 3) == list(audit[1:4])
    assert recording.audit_around(recording.start_ns, 3) == list(audit[:3])
    assert recording.audit_around(recording.end_ns, 8) == list(audit)
    assert recording.audit_around(recording.end_ns, 0) == []


def test_audit_around_keeps_a_third_of_its_places_for_what_comes_after(tmp_path: Path) -> None:
    path = tmp_path / "long.mcap"
    write_long_recording(path, 4_000, every_event=200)
    with open_recording(path) as recording:
        times = [a.time_ns for a in recording.audit]
        assert len(times) == 20
        around = recording.audit_around(times[10], 9)
        assert [a.time_ns for a in around] == times[5:14]  # 6 up to it, 3 after
        assert [a.time_ns for a in recording.audit_around(times[1], 9)] == times[:9]
        assert [a.time_ns for a in recording.audit_around(times[-1], 9)] == times[-9:]


def test_the_worlds_as_recorded_and_the_one_at_each_time(
    session: Session, recording: Recording
) -> None:
    recorded = [(at, json.loads(d)) for t, at, d in messages(session.path) if t == WORLD]
    assert [w.time_ns for w in recording.worlds] == [at for at, _ in recorded]
    first, edited = recording.worlds
    assert (first.world.name, first.world.revision) == ("example-tank", 1)
    assert edited.world.revision == 2 and len(edited.world.objects) == len(first.world.objects) - 1
    assert (
        first.world.hash == recorded[0][1]["hash"] and edited.world.hash == recorded[1][1]["hash"]
    )
    assert recording.world_at(recording.start_ns - 1) is first
    assert recording.world_at(edited.time_ns - 1) is first
    assert recording.world_at(edited.time_ns) is edited
    assert recording.world_at(recording.end_ns) is edited


def test_a_long_recording_is_indexed_without_reading_its_chunks_and_seeks_to_any_state(
    tmp_path: Path,
) -> None:
    path = tmp_path / "long.mcap"
    times = write_long_recording(path, 10_000, chunk_bytes=16_000)
    with open_recording(path) as recording:
        # Opening read the indexes and the chunks of the events (a stop and an audit
        # record every 1000 states), not the states' chunks.
        chunks = len(recording._file.chunk_indexes)
        assert chunks > 500 and recording._file.chunks_read <= 20
        assert recording.times_ns.tolist() == times
        rng = random.Random(3)
        for _ in range(200):
            k = rng.randrange(len(times))
            t = times[k] + rng.randrange(0, times[1] - times[0])  # any time up to the next
            state = recording.state_at(t)
            assert state.tick == k + 1 and state.time_s == k * 0.02
            assert state.q_measured[0] == np.sin(k / 500.0)
        assert len(recording._file._chunks) <= CHUNKS_KEPT
        assert len([e for e in recording.events if e.kind == "stop"]) == 10


def test_a_killed_recorders_file_opens_to_its_last_whole_chunk(tmp_path: Path) -> None:
    whole = tmp_path / "whole.mcap"
    times = write_long_recording(whole, 3_000, chunk_bytes=16_000)
    killed = tmp_path / "killed.mcap"
    killed.write_bytes(whole.read_bytes()[: whole.stat().st_size * 2 // 3])  # mid-chunk
    readable = [at for at, _ in states(killed)]
    assert 0 < len(readable) < len(times)
    copied: list[Path] = []
    with open_recording(killed, on_copy=copied.append) as recording:
        assert not recording.complete and copied == [killed]
        assert recording.times_ns.tolist() == readable == times[: len(readable)]
        last = recording.state(len(recording) - 1)
        assert last.tick == len(readable)
        scratch = recording._scratch
        assert scratch is not None and scratch.exists()
    assert not scratch.exists()  # the indexed copy goes with the recording


def test_a_missing_file_a_file_that_is_not_mcap_and_one_without_states_are_refused(
    tmp_path: Path,
) -> None:
    with pytest.raises(NotARecordingError, match="no such file"):
        open_recording(tmp_path / "nowhere.mcap")
    with pytest.raises(NotARecordingError, match="a folder, not a recording"):
        open_recording(tmp_path)
    text = tmp_path / "notes.mcap"
    text.write_text("an engineer's notes, not a recording\n")
    with pytest.raises(NotARecordingError, match="not an MCAP recording"):
        open_recording(text)
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(NotARecordingError):
        open_recording(tmp_path / "empty.mcap")
    files = RecordingFiles(
        tmp_path / "logs", CHANNELS, max_bytes=10**9, file_bytes=10**8, file_seconds=60.0
    )
    files.write(LOG, 10**18, log_message(1e9, fox.LogLevel.Info, "mode teleop"))
    written = files.path
    files.close()
    assert written is not None
    with pytest.raises(NoStatesError, match=f"no controller state on {STATE}"):
        open_recording(written)


def test_log_text_reads_the_line_of_a_foxglove_log_message() -> None:
    for text in ("E-STOP latched", "stop: e-stop (x)", "é" * 300, ""):
        assert log_text(log_message(1.8e9, fox.LogLevel.Warning, text)) == text
    with pytest.raises(ValueError):
        log_text(b"\x0f\x01")
