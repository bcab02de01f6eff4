"""A recording opened for replay: the time of every state, event, audit record and world.

`open_recording` builds the index once: the log time and position of every state (read
from the file's own indexes, never its chunks), and the few messages of the sparse
channels decoded whole: the log's stops, faults, refusals and e-stops, the audit records,
the worlds. A state is then read when it is shown (`state_at`: one chunk, kept among the
last few, so playback reads on through it). A file without a summary (its recorder was
killed) is first copied whole-chunk by whole-chunk into an indexed file of its own
(`app.recorder.read.cut`), removed again by `close`.

    with open_recording(path) as recording:
        recording.times_ns                      # (N,) int64, the states' log times
        recording.state_at(t_ns)                # the state as it was at t: ControllerState
        recording.next_event(t_ns, ("stop", "estop"))
        recording.audit_around(t_ns, 8)         # the records nearest t, in time order
        recording.world_at(t_ns)                # the world the station ran then, or None

Times are ns since the epoch, as the recording logs them. Independent of viser.
"""

from __future__ import annotations

import bisect
import dataclasses
import json
import logging
import shutil
import tempfile
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from types import TracebackType
from typing import Literal, NamedTuple, get_args

import numpy as np
from mcap.reader import make_reader

from app.access.audit import AuditRecord
from app.recorder.channels import AUDIT, LOG, STATE, WORLD
from app.recorder.codec import state_from_json
from app.recorder.read import cut
from app.replay._indexed import UNREADABLE, IndexedFile, NoSummaryError
from app.replay.errors import NoStatesError, NotARecordingError
from emma.control.state import ControllerState
from emma.world.file import World, parse_world

log = logging.getLogger("emma.replay")

EventKind = Literal["estop", "stop", "fault", "refusal", "command", "note"]
EVENT_KINDS: tuple[EventKind, ...] = get_args(EventKind)
"""estop: the e-stop latched; stop: a new stop reason; fault: a fault latched; refusal: the
controller refused a command; command: an audit record (who commanded what); note: the
log's other lines (an e-stop reset, a fault cleared, a mode change, states lost)."""

_LOG_KINDS: tuple[tuple[str, EventKind], ...] = (
    ("E-STOP latched", "estop"),
    ("stop: ", "stop"),
    ("fault: ", "fault"),
    ("refused: ", "refusal"),
)
"""How `app.recorder.channels.events` begins each line of the log, by kind."""


class Event(NamedTuple):
    """Something the recording says happened at `time_ns`, in words."""

    time_ns: int
    kind: EventKind
    text: str


class AuditEntry(NamedTuple):
    """An audit record and its log time (when it was stored)."""

    time_ns: int
    record: AuditRecord


class RecordedWorld(NamedTuple):
    """A world the station ran from `time_ns` on."""

    time_ns: int
    world: World


class Recording:
    """One recording's index and its states by time; thread-safe. Build with
    `open_recording`; `close` (or `with`) when done."""

    def __init__(
        self,
        path: Path,
        file: IndexedFile,
        *,
        complete: bool,
        events: Sequence[Event],
        audit: Sequence[AuditEntry],
        worlds: Sequence[RecordedWorld],
        scratch: Path | None = None,
    ) -> None:
        where = file.positions(STATE)
        if len(where.log_time_ns) == 0:
            file.close()
            if scratch is not None:
                shutil.rmtree(scratch, ignore_errors=True)
            raise NoStatesError(
                f"{path}: no controller state on {STATE}: not a recording of the station, "
                "or one whose recorder stopped before its first state"
            )
        self.path = path
        self.complete = complete
        """False: the file had no summary (its recorder was killed); read to its last chunk."""
        self._file = file
        self._chunk = where.chunk
        self._offset = where.offset
        self.times_ns: np.ndarray = where.log_time_ns
        """(N,) int64: every state's log time, ns since the epoch, in order."""
        self.times_ns.flags.writeable = False
        self.events: tuple[Event, ...] = tuple(sorted(events, key=lambda e: e.time_ns))
        """The log's lines and the audit records (kind "command"), in time order."""
        self.audit: tuple[AuditEntry, ...] = tuple(sorted(audit, key=lambda a: a.time_ns))
        self.worlds: tuple[RecordedWorld, ...] = tuple(sorted(worlds, key=lambda w: w.time_ns))
        self._event_times = [e.time_ns for e in self.events]
        self._audit_times = [a.time_ns for a in self.audit]
        self._world_times = [w.time_ns for w in self.worlds]
        self._scratch = scratch

    def __enter__(self) -> Recording:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()
        if self._scratch is not None:
            shutil.rmtree(self._scratch, ignore_errors=True)

    # ------------------------------------------------------------------ states

    def __len__(self) -> int:
        return len(self.times_ns)

    @property
    def start_ns(self) -> int:
        return int(self.times_ns[0])

    @property
    def end_ns(self) -> int:
        return int(self.times_ns[-1])

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9

    def index_at(self, t_ns: int) -> int:
        """The state shown at `t_ns`: the last one logged at or before it (the first
        before the recording starts)."""
        k = int(np.searchsorted(self.times_ns, t_ns, side="right")) - 1
        return min(max(k, 0), len(self.times_ns) - 1)

    def state(self, k: int) -> ControllerState:
        """State `k` (0 .. N-1) as it was published, bit for bit."""
        if not 0 <= k < len(self.times_ns):
            raise IndexError(f"state {k} of a recording of {len(self.times_ns)} states")
        return state_from_json(self._file.message(self._chunk[k], self._offset[k]))

    def state_at(self, t_ns: int) -> ControllerState:
        """The state as it was at `t_ns` (the last one logged at or before it)."""
        return self.state(self.index_at(t_ns))

    # ------------------------------------------------------------------ events

    def next_event(self, t_ns: int, kinds: Iterable[EventKind] = EVENT_KINDS) -> Event | None:
        """The first event of `kinds` logged after `t_ns`, or None."""
        wanted = set(kinds)
        for k in range(bisect.bisect_right(self._event_times, t_ns), len(self.events)):
            if self.events[k].kind in wanted:
                return self.events[k]
        return None

    def previous_event(self, t_ns: int, kinds: Iterable[EventKind] = EVENT_KINDS) -> Event | None:
        """The last event of `kinds` logged before `t_ns`, or None."""
        wanted = set(kinds)
        for k in range(bisect.bisect_left(self._event_times, t_ns) - 1, -1, -1):
            if self.events[k].kind in wanted:
                return self.events[k]
        return None

    def audit_around(self, t_ns: int, n: int) -> list[AuditEntry]:
        """Up to `n` audit records nearest `t_ns`, in time order: those at or before it
        and, for the last third of the places, those just after (more of either side where
        the other runs out)."""
        if n <= 0:
            return []
        split = bisect.bisect_right(self._audit_times, t_ns)
        after = min(n // 3, len(self.audit) - split)
        start = max(0, split - (n - after))
        return list(self.audit[start : min(len(self.audit), start + n)])

    def world_at(self, t_ns: int) -> RecordedWorld | None:
        """The world the station ran at `t_ns`: the last recorded at or before it (the
        first, before any), or None if the recording holds none."""
        if not self.worlds:
            return None
        k = bisect.bisect_right(self._world_times, t_ns) - 1
        return self.worlds[max(k, 0)]


def open_recording(path: Path, *, on_copy: Callable[[Path], None] | None = None) -> Recording:
    """Index recording `path` for replay.

    on_copy(path): called before a file without a summary is copied into an indexed one
    (a one-hour file takes some 20 s), to say so. Raises `NotARecordingError` (missing,
    unreadable, not MCAP) or `NoStatesError`.
    """
    path = Path(path)
    if path.is_dir():
        raise NotARecordingError(f"{path}: a folder, not a recording (an .mcap file)")
    if not path.is_file():
        raise NotARecordingError(f"{path}: no such file")
    try:
        file = IndexedFile(path)
    except NoSummaryError:
        _check_magic(path)
        if on_copy is not None:
            on_copy(path)
        return _open_cut_short(path)
    except UNREADABLE as error:
        raise NotARecordingError(f"{path}: not an MCAP recording ({_why(error)})") from None
    return _index(path, file, complete=True)


def _open_cut_short(path: Path) -> Recording:
    """A file without a summary: its whole chunks copied into an indexed file of its own."""
    scratch = Path(tempfile.mkdtemp(prefix="emma-replay-"))
    copy = scratch / path.name
    try:
        cut([path], 0, 2**63 - 1, copy)
        file = IndexedFile(copy)
    except (NoSummaryError, *UNREADABLE) as error:
        shutil.rmtree(scratch, ignore_errors=True)
        raise NotARecordingError(f"{path}: not a readable recording ({_why(error)})") from None
    return _index(path, file, complete=False, scratch=scratch)


def _check_magic(path: Path) -> None:
    try:
        with open(path, "rb") as stream:
            make_reader(stream)
    except UNREADABLE as error:
        raise NotARecordingError(f"{path}: not an MCAP recording ({_why(error)})") from None


def _index(
    path: Path, file: IndexedFile, *, complete: bool, scratch: Path | None = None
) -> Recording:
    try:
        events = [_log_event(at, data) for at, data in _messages(file, LOG)]
        audit = [entry for at, data in _messages(file, AUDIT) if (entry := _audit(at, data))]
        events += [_command_event(entry) for entry in audit]
        worlds = [w for at, data in _messages(file, WORLD) if (w := _world(path, at, data))]
    except UNREADABLE as error:
        file.close()
        raise NotARecordingError(f"{path}: not a readable recording ({_why(error)})") from None
    return Recording(
        path, file, complete=complete, events=events, audit=audit, worlds=worlds, scratch=scratch
    )


def _messages(file: IndexedFile, topic: str) -> list[tuple[int, bytes]]:
    where = file.positions(topic)
    return [
        (int(at), file.message(chunk, offset))
        for at, chunk, offset in zip(where.log_time_ns, where.chunk, where.offset, strict=True)
    ]


def _log_event(at: int, data: bytes) -> Event:
    text = log_text(data)
    kind: EventKind = next((k for start, k in _LOG_KINDS if text.startswith(start)), "note")
    return Event(at, kind, text)


def _audit(at: int, data: bytes) -> AuditEntry | None:
    try:
        fields = json.loads(data)
        names = [f.name for f in dataclasses.fields(AuditRecord)]
        return AuditEntry(at, AuditRecord(**{name: fields.get(name) for name in names}))
    except (ValueError, TypeError, AttributeError) as error:
        log.warning("an audit record at %d ns is unreadable: %s", at, error)
        return None


def _command_event(entry: AuditEntry) -> Event:
    return Event(entry.time_ns, "command", audit_words(entry.record))


def audit_words(record: AuditRecord) -> str:
    """An audit record in a line: who, from where, what, and its outcome."""
    who = f"{record.user} ({record.role})" if record.user else "not signed in"
    outcome = f"refused: {record.reason or ''}" if record.outcome == "refused" else record.outcome
    return f"{who}, {record.source}: {record.kind} — {outcome}"


def _world(path: Path, at: int, data: bytes) -> RecordedWorld | None:
    try:
        about = json.loads(data)
        world = parse_world(str(about["toml"]), source=f"{path.name}'s world at {at} ns")
    except Exception as error:  # a world the replay cannot draw: the others still are
        log.warning("a world recorded at %d ns is unreadable: %s", at, error)
        return None
    return RecordedWorld(at, world)


def log_text(data: bytes) -> str:
    """The text of a `foxglove.Log` message (its field 3), read from the protobuf wire
    format (foxglove-sdk writes these messages but reads none)."""
    text = ""
    at = 0
    while at < len(data):
        key, at = _varint(data, at)
        field, wire = key >> 3, key & 7
        if wire == 0:
            _, at = _varint(data, at)
        elif wire == 1:
            at += 8
        elif wire == 5:
            at += 4
        elif wire == 2:
            size, at = _varint(data, at)
            if field == 3:
                text = data[at : at + size].decode("utf-8", errors="replace")
            at += size
        else:
            raise ValueError(f"not a foxglove.Log message (wire type {wire})")
    return text


def _varint(data: bytes, at: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        if at >= len(data):
            raise ValueError("not a foxglove.Log message (cut short)")
        byte = data[at]
        at += 1
        value |= (byte & 0x7F) << shift
        if not byte & 0x80:
            return value, at
        shift += 7


def _why(error: BaseException) -> str:
    return str(error) or type(error).__name__


__all__ = [
    "EVENT_KINDS",
    "AuditEntry",
    "Event",
    "EventKind",
    "RecordedWorld",
    "Recording",
    "audit_words",
    "log_text",
    "open_recording",
]
