"""Reading recordings back: their messages and states, what each file holds, a window cut.

A file closed cleanly has its summary (times, counts, chunk indexes): `about` reads it
there and `cut` reads only the chunks inside its window. A file whose recorder was killed
ends inside a chunk or after one: `messages` reads every whole chunk (their CRCs checked)
and stops there, saying so (`Messages.complete`); `about` and `cut` read it so too.

    for topic, log_time_ns, data in messages(path): ...
    for log_time_ns, state in states(path): ...      # the published ControllerStates
    about(path)                                       # FileSummary: times, counts, size
    summaries(folder)                                 # about() of each, oldest first
    cut([paths], since_ns, until_ns, out)             # a window into a new file
"""

from __future__ import annotations

import heapq
import re
import struct
from collections import Counter
from collections.abc import Iterable, Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import BinaryIO, NamedTuple

from mcap.exceptions import McapError
from mcap.reader import SeekingReader, make_reader
from mcap.records import Channel as ChannelRecord
from mcap.records import Chunk, Message, MessageIndex, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary
from mcap.writer import CompressionType, Writer

from app.recorder.channels import SCENE, STATE, WORLD
from app.recorder.codec import state_from_json
from app.recorder.files import LIBRARY, NAME_PATTERN, PROFILE, recordings
from emma.control.state import ControllerState

_TRUNCATED = (McapError, struct.error, EOFError, ValueError)
"""What the reader raises where a killed recorder's file ends."""
_MAGIC = b"\x89MCAP0\r\n"
"""MCAP's magic bytes: a file's first and, once its writer finished it, its last."""
_REORDER_NS = 30 * 10**9
"""How far back in log time a file without a summary is put in order as it is read: its
audit records trail its states by the recorder's look at the trail (a quarter second), a
world or a lag by at most the ring's ten seconds."""
_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
CONTEXT = (WORLD, SCENE)
"""What a cut carries from before its window: what the tank holds, to draw it."""


class Messages:
    """The messages of one file, in the order written (iterate once); `complete` after
    the last: False if the file ended before its summary (its recorder was killed)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.complete = False
        self.channels: dict[int, ChannelRecord] = {}
        self.schemas: dict[int, Schema] = {}

    def __iter__(self) -> Iterator[tuple[str, int, bytes]]:
        for channel, message in self._records():
            yield channel.topic, message.log_time, message.data

    def _records(self) -> Iterator[tuple[ChannelRecord, Message]]:
        with open(self.path, "rb") as stream:
            records = StreamReader(stream, validate_crcs=True).records
            try:
                for record in records:
                    if isinstance(record, Message):
                        yield self.channels[record.channel_id], record
                    elif isinstance(record, ChannelRecord):
                        self.channels[record.id] = record
                    elif isinstance(record, Schema):
                        self.schemas[record.id] = record
                self.complete = True
            except _TRUNCATED:
                self.complete = False


def messages(path: Path) -> Messages:
    """The messages of recording `path` (topic, log time in ns since the epoch, data)."""
    return Messages(path)


def states(path: Path) -> Iterator[tuple[int, ControllerState]]:
    """The controller states recorded in `path`, in order, with their log times (ns)."""
    for topic, log_time, data in messages(path):
        if topic == STATE:
            yield log_time, state_from_json(data)


class FileSummary(NamedTuple):
    """What one recording holds: its earliest and latest log times (None when it holds
    no message), how many messages and states, whether it was closed cleanly."""

    name: str
    bytes: int
    start: datetime | None
    end: datetime | None
    messages: int
    states: int
    complete: bool


def about(path: Path) -> FileSummary:
    """`path`'s first and last times, its message and state counts, whether it is whole:
    from its summary when it was closed cleanly, else by reading it through."""
    with open(path, "rb") as stream:
        indexed = _indexed(stream)
        if indexed is not None:
            return _from_summary(path, indexed[1], stream)
    return _scanned(path)


def summaries(folder: Path) -> list[FileSummary]:
    """What each recording of `folder` holds, oldest first (none when there is no such
    folder; a file removed meanwhile to keep the folder under its cap is left out, and so
    is one not named as the recorder names its files)."""
    found = []
    for path in recordings(folder):
        if not re.fullmatch(NAME_PATTERN, path.name):
            continue  # not the recorder's (a copy, a cut named like one)
        try:
            found.append(about(path))
        except FileNotFoundError:
            continue
    return found


def _from_summary(path: Path, summary: Summary, stream: BinaryIO) -> FileSummary:
    statistics = summary.statistics
    assert statistics is not None  # `_indexed` returns only summaries with statistics
    counts = statistics.channel_message_counts
    state_count = sum(counts.get(k, 0) for k, c in summary.channels.items() if c.topic == STATE)
    empty = statistics.message_count == 0
    return FileSummary(
        path.name,
        _size(stream),
        None if empty else datetime_of(statistics.message_start_time),
        None if empty else datetime_of(statistics.message_end_time),
        statistics.message_count,
        state_count,
        True,
    )


def _scanned(path: Path) -> FileSummary:
    """What a file without a summary holds, read chunk by chunk: each chunk's times from
    its header and its counts from the message indexes after it, without decompressing
    it (only the first, which names the channels, and a last one that has no index yet:
    the recorder was killed between the two)."""
    times: list[int] = []
    counts: Counter[int] = Counter()
    topics: dict[int, str] = {}
    complete = False
    pending: Chunk | None = None  # a chunk read whose messages are not counted yet
    counted = False  # the last chunk counted by decompressing it: its indexes add nothing
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, emit_chunks=True, validate_crcs=True).records:
                if isinstance(record, Chunk):
                    if pending is not None:  # it had no index after it
                        _count_inside(pending, counts, topics, times)
                    pending, counted = record, not topics
                    if counted:  # the first chunk: the channels are registered there
                        _count_inside(record, counts, topics, times)
                        pending = None
                    elif record.uncompressed_size:
                        times += [record.message_start_time, record.message_end_time]
                elif isinstance(record, MessageIndex):
                    if not counted:
                        counts[record.channel_id] += len(record.records)
                    pending = None
                elif isinstance(record, ChannelRecord):
                    topics[record.id] = record.topic
            complete = True
        except _TRUNCATED:
            complete = False
    if pending is not None:
        _count_inside(pending, counts, topics, times)
    return FileSummary(
        path.name,
        path.stat().st_size,
        datetime_of(min(times)) if times else None,
        datetime_of(max(times)) if times else None,
        sum(counts.values()),
        sum(n for k, n in counts.items() if topics.get(k) == STATE),
        complete,
    )


def _count_inside(
    chunk: Chunk, counts: Counter[int], topics: dict[int, str], times: list[int]
) -> None:
    """Count a chunk's messages by decompressing it (its channels learnt too)."""
    for record in breakup_chunk(chunk, validate_crc=True):
        if isinstance(record, Message):
            counts[record.channel_id] += 1
            times.append(record.log_time)
        elif isinstance(record, ChannelRecord):
            topics[record.id] = record.topic


def cut(paths: Iterable[Path], since_ns: int, until_ns: int, out: Path) -> int:
    """Every message of `paths` logged in [since_ns, until_ns] into a new file `out`, in
    log-time order (its channels and schemas as recorded); returns how many. The world
    and the scene in force at `since_ns` (the last of each logged before it) come first,
    logged at `since_ns`, so that the cut opens with the tank drawn as each recording
    does. Only the files whose times meet the window are read (of a cleanly closed file,
    only its chunks that do). `out` must not exist."""
    written = 0
    with open(out, "xb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile=PROFILE, library=LIBRARY)
        ids: dict[str, int] = {}
        schema_ids: dict[tuple[str, str, bytes], int] = {}
        # Oldest first (by name: its start), so that messages of one time come in the
        # order written, also where a file ends and the next begins.
        ordered = sorted(paths, key=lambda p: p.name)
        windows = [_window(p, since_ns, until_ns) for p in ordered]
        context = _context(ordered, since_ns)
        for log_time, _, channel, schema, data in heapq.merge(context, *windows, key=_log_time):
            if channel.topic not in ids:
                key = (schema.name, schema.encoding, schema.data)
                if key not in schema_ids:
                    schema_ids[key] = writer.register_schema(*key)
                ids[channel.topic] = writer.register_channel(
                    channel.topic, channel.message_encoding, schema_ids[key]
                )
            written += 1
            writer.add_message(
                ids[channel.topic], log_time=log_time, data=data, publish_time=log_time,
                sequence=written,
            )  # fmt: skip
        writer.finish()
    return written


class _Timed(NamedTuple):
    """A message of a window: its log time first, then the order read (the key of the
    merge of several files)."""

    log_time: int
    order: int
    channel: ChannelRecord
    schema: Schema
    data: bytes


def _log_time(timed: _Timed) -> int:
    return timed.log_time


def _window(path: Path, since_ns: int, until_ns: int) -> Iterator[_Timed]:
    """`path`'s messages logged in [since_ns, until_ns], in log-time order."""
    with open(path, "rb") as stream:
        indexed = _indexed(stream)
        if indexed is None:
            yield from _in_order(_scanned_window(path, since_ns, until_ns), _REORDER_NS)
            return
        reader, summary = indexed
        statistics = summary.statistics
        assert statistics is not None
        if (
            statistics.message_count == 0
            or statistics.message_end_time < since_ns
            or statistics.message_start_time > until_ns
        ):
            return
        found = reader.iter_messages(starting_at=since_ns, ending_at=until_ns)
        for order, (schema, channel, message) in enumerate(found):
            assert schema is not None  # every channel of a recording has its schema
            yield _Timed(message.log_time, order, channel, schema, message.data)


def _context(paths: list[Path], since_ns: int) -> list[_Timed]:
    """The last world and scene messages logged before `since_ns` in `paths` (oldest
    first), as if logged at `since_ns`. Newest file first: each file opens with both, so
    the file that holds `since_ns` has them, and no older one is read."""
    last: dict[str, _Timed] = {}
    for path in reversed([p for p in paths if _started(p) <= since_ns]):
        for timed in _before(path, since_ns, CONTEXT):
            if timed.log_time >= last.get(timed.channel.topic, timed).log_time:
                last[timed.channel.topic] = timed
        if len(last) == len(CONTEXT):
            break
    return [
        last[topic]._replace(log_time=since_ns, order=k - len(CONTEXT))
        for k, topic in enumerate(CONTEXT)
        if topic in last
    ]


def _started(path: Path) -> int:
    """When recording `path` was started (its name says), ns since the epoch; 0 for a
    file not named as the recorder names them."""
    try:
        at = datetime.strptime(path.name, "emma-%Y%m%dT%H%M%S.%fZ.mcap")
    except ValueError:
        return 0
    return log_time_of(at)


def _before(path: Path, before_ns: int, topics: tuple[str, ...]) -> Iterator[_Timed]:
    """`path`'s messages on `topics` logged before `before_ns` (through the index of a
    cleanly closed file: only the chunks that hold them are read)."""
    with open(path, "rb") as stream:
        indexed = _indexed(stream)
        if indexed is None:
            scanned = _scanned_window(path, 0, before_ns - 1)
            yield from (timed for timed in scanned if timed.channel.topic in topics)
            return
        reader, summary = indexed
        statistics = summary.statistics
        assert statistics is not None
        held = [
            c.topic
            for k, c in summary.channels.items()
            if c.topic in topics and statistics.channel_message_counts.get(k, 0)
        ]
        if not held or statistics.message_start_time >= before_ns:
            return
        found = reader.iter_messages(topics=held, ending_before=before_ns)
        for order, (schema, channel, message) in enumerate(found):
            assert schema is not None
            yield _Timed(message.log_time, order, channel, schema, message.data)


def _scanned_window(path: Path, since_ns: int, until_ns: int) -> Iterator[_Timed]:
    read = messages(path)
    for order, (channel, message) in enumerate(read._records()):
        if since_ns <= message.log_time <= until_ns:
            schema = read.schemas[channel.schema_id]
            yield _Timed(message.log_time, order, channel, schema, message.data)


def _in_order(found: Iterable[_Timed], horizon_ns: int) -> Iterator[_Timed]:
    """`found` in log-time order, where no message comes more than `horizon_ns` after a
    later one (one that does comes as soon as it is read: late, never lost)."""
    waiting: list[_Timed] = []
    for timed in found:
        heapq.heappush(waiting, timed)
        while waiting[0].log_time < timed.log_time - horizon_ns:
            yield heapq.heappop(waiting)
    while waiting:
        yield heapq.heappop(waiting)


def _indexed(stream: BinaryIO) -> tuple[SeekingReader, Summary] | None:
    """A reader of the open file `stream` and its summary, or None when the file has no
    summary with statistics (its recorder was killed, or it is being written)."""
    size = _size(stream)
    if size < 2 * len(_MAGIC):
        return None
    stream.seek(size - len(_MAGIC))
    if stream.read(len(_MAGIC)) != _MAGIC:
        return None
    stream.seek(0)
    try:
        reader = make_reader(stream)
        summary = reader.get_summary()
    except _TRUNCATED:
        return None
    if summary is None or summary.statistics is None or not isinstance(reader, SeekingReader):
        return None
    return reader, summary


def _size(stream: BinaryIO) -> int:
    return stream.seek(0, 2)


def datetime_of(log_time_ns: int) -> datetime:
    """The UTC time of a log time (ns since the epoch), to the microsecond below."""
    return _EPOCH + timedelta(microseconds=log_time_ns // 1000)


def log_time_of(at: datetime) -> int:
    """The log time (ns since the epoch) of `at`; a time without a zone is UTC."""
    at = at if at.tzinfo is not None else at.replace(tzinfo=UTC)
    return (at - _EPOCH) // timedelta(microseconds=1) * 1000


__all__ = [
    "FileSummary",
    "Messages",
    "about",
    "cut",
    "datetime_of",
    "log_time_of",
    "messages",
    "states",
    "summaries",
]
