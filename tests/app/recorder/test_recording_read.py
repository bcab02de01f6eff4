"""What a recording holds, read from its summary when it was closed cleanly and by reading
it through when not; a window cut from several files, in log-time order, reading only the
files (and chunks) that meet it."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_recorder import MODEL, _files, _run, _session

from app.control.board import StateBoard
from app.recorder import read
from app.recorder.channels import CHANNELS, LOG, STATE
from app.recorder.files import NAME_PATTERN, RecordingFiles, file_name, recordings
from app.recorder.process import Recorder
from app.recorder.read import (
    FileSummary,
    about,
    cut,
    datetime_of,
    log_time_of,
    messages,
)
from emma.control.clock import FakeClock
from emma.control.controller import Controller


def _scan(path: Path) -> FileSummary:
    """What `path` holds, counted message by message (what `about` must agree with)."""
    read_through = messages(path)
    found = [(topic, at) for topic, at, _ in read_through]
    times = [at for _, at in found]
    return FileSummary(
        path.name,
        path.stat().st_size,
        datetime_of(min(times)) if times else None,
        datetime_of(max(times)) if times else None,
        len(found),
        sum(topic == STATE for topic, _ in found),
        read_through.complete,
    )


def _recorded(folder: Path, wall_offset_s: float = 1.8e9, **options: float) -> list[Path]:
    """A teleop session and an e-stop, recorded into `folder` (closed cleanly), its states'
    log times `wall_offset_s` after the epoch."""
    ring = StateBoard.create_ring()
    files = _files(folder, **options)
    recorder = Recorder(ring, MODEL, wall_offset_s, files=files)
    _session(ring, recorder)
    recorder.poll()
    files.close()
    return recordings(folder)


def _rotated(folder: Path) -> list[Path]:
    """Several small files of one recording, oldest first."""
    ring = StateBoard.create_ring()
    files = _files(folder, file_bytes=12_000)
    files.chunk_bytes = 3_000
    recorder = Recorder(ring, MODEL, 1.8e9, files=files)
    controller = Controller(MODEL, None, clock=FakeClock())
    for _ in range(8):
        _run(controller, ring, 15)
        recorder.poll()
    files.close()
    kept = recordings(folder)
    assert len(kept) >= 3
    return kept


def _cut_short(path: Path, out: Path, keep: float = 0.7) -> Path:
    """`path` as a killed recorder leaves it: its first `keep` of bytes."""
    data = path.read_bytes()
    out.write_bytes(data[: int(len(data) * keep)])
    return out


def test_a_cleanly_closed_file_is_summed_up_from_its_summary_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (path,) = _recorded(tmp_path)
    expected = _scan(path)
    assert expected.complete and expected.states > 0 and expected.messages > expected.states

    def no_reading_through(path: Path) -> None:
        raise AssertionError("read through although the file has its summary")

    monkeypatch.setattr(read, "messages", no_reading_through)
    assert about(path) == expected


def test_a_file_cut_short_is_summed_up_by_reading_it_through(tmp_path: Path) -> None:
    (path,) = _recorded(tmp_path / "recordings", chunk_bytes=4_000)
    whole = about(path)
    short = _cut_short(path, tmp_path / "emma-20270101T000000.000Z.mcap")
    summary = about(short)
    assert summary == _scan(short)
    assert not summary.complete and 0 < summary.states < whole.states
    assert summary.start == whole.start and summary.end is not None and summary.end < whole.end
    # Nothing readable at all: no times, no counts, and no error.
    empty = tmp_path / "emma-20270101T000001.000Z.mcap"
    empty.write_bytes(path.read_bytes()[:20])
    assert about(empty) == FileSummary(empty.name, 20, None, None, 0, 0, False)


def test_a_window_cut_from_several_files_comes_in_log_time_order(tmp_path: Path) -> None:
    kept = _rotated(tmp_path / "recordings")
    every = [(t, at, d) for path in kept for t, at, d in messages(path)]
    times = sorted(at for _, at, _ in every)
    since, until = times[len(times) // 5], times[4 * len(times) // 5]
    # The files in any order: the cut is in log-time order all the same.
    n = cut(reversed(kept), since, until, tmp_path / "window.mcap")
    inside = sorted((m for m in every if since <= m[1] <= until), key=lambda m: m[1])
    got = list(messages(tmp_path / "window.mcap"))
    assert n == len(got) == len(inside) and got == inside


def test_a_cut_reads_only_the_files_that_meet_its_window(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    kept = _rotated(tmp_path / "recordings")
    middle = about(kept[1])
    assert middle.start is not None and middle.end is not None
    # Inside the middle file, clear of where its neighbours meet it.
    since = log_time_of(middle.start) + 10**6
    until = log_time_of(middle.end) - 10**6
    read_from: list[str] = []
    iter_messages = read.SeekingReader.iter_messages

    def spy(self: read.SeekingReader, *args: Any, **kwargs: Any) -> Iterator[Any]:
        read_from.append(Path(self._stream.name).name)
        return iter_messages(self, *args, **kwargs)

    monkeypatch.setattr(read.SeekingReader, "iter_messages", spy)
    n = cut(kept, since, until, tmp_path / "middle.mcap")
    inside = [at for _, at, _ in messages(kept[1]) if since <= at <= until]
    assert n == len(inside) > 0 and read_from == [kept[1].name]


def test_a_cut_takes_a_file_cut_short_too_and_puts_it_in_order(tmp_path: Path) -> None:
    folder = tmp_path / "recordings"
    files = RecordingFiles(
        folder, CHANNELS, max_bytes=10**9, file_bytes=10**8, file_seconds=3600.0,
        chunk_bytes=500,
    )  # fmt: skip
    # A log message that trails the ones after it, as an audit record trails the states.
    times = [10, 20, 40, 30, 50, *range(60, 400, 10)]
    for at in times:
        files.write(LOG, at * 10**9, f"at {at}".encode() * 20)
    assert files.path is not None
    open_file = shutil.copy(files.path, tmp_path / "emma-20270101T000000.000Z.mcap")
    files.close()
    for path in (Path(open_file), files.path):
        out = tmp_path / f"cut-{path.name}"
        n = cut([path], 15 * 10**9, 300 * 10**9, out)
        got = [at // 10**9 for _, at, _ in messages(out)]
        assert got == sorted(got) and n == len(got)
        assert got[:4] == [20, 30, 40, 50]
    assert not about(Path(open_file)).complete


def test_names_of_recordings_match_the_pattern_and_nothing_else_does() -> None:
    import re
    from datetime import UTC, datetime

    name = file_name(datetime(2026, 12, 24, 23, 15, 0, 123_000, tzinfo=UTC))
    assert name == "emma-20261224T231500.123Z.mcap" and re.fullmatch(NAME_PATTERN, name)
    for bad in ("../emma-20261224T231500.123Z.mcap", "emma-20261224T231500.123Z.mcap\n",
                "emma-2026.mcap", "notes.txt", ".."):  # fmt: skip
        assert not re.fullmatch(NAME_PATTERN, bad)
