"""Reading recordings back: their messages and states, what each file holds, a window cut.

A file closed cleanly has its summary; one whose recorder was killed ends inside a chunk
or after one: `messages` reads every whole chunk (their CRCs checked) and stops there,
saying so (`Messages.complete`).

    for topic, log_time_ns, data in messages(path): ...
    for log_time_ns, state in states(path): ...      # the published ControllerStates
    about(path)                                       # FileSummary: times, counts, size
    cut([paths], since_ns, until_ns, out)             # a window into a new file
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import NamedTuple

from mcap.exceptions import McapError
from mcap.records import Channel as ChannelRecord
from mcap.records import Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from app.recorder.channels import STATE
from app.recorder.codec import state_from_json
from app.recorder.files import LIBRARY, PROFILE
from emma.control.state import ControllerState

_TRUNCATED = (McapError, struct.error, EOFError, ValueError)
"""What the reader raises where a killed recorder's file ends."""


class Messages:
    """The messages of one file, in the order written (iterate once); `complete` after
    the last: False if the file ended before its summary (its recorder was killed)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.complete = False
        self.channels: dict[int, ChannelRecord] = {}
        self.schemas: dict[int, Schema] = {}

    def __iter__(self) -> Iterator[tuple[str, int, bytes]]:
        with open(self.path, "rb") as stream:
            records = StreamReader(stream, validate_crcs=True).records
            try:
                for record in records:
                    if isinstance(record, Message):
                        channel = self.channels[record.channel_id]
                        yield channel.topic, record.log_time, record.data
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
    """What one recording holds."""

    name: str
    bytes: int
    start: datetime | None
    end: datetime | None
    messages: int
    states: int
    complete: bool


def about(path: Path) -> FileSummary:
    """`path`'s first and last times, its message and state counts, whether it is whole."""
    first = last = None
    count = state_count = 0
    read = messages(path)
    for topic, log_time, _ in read:
        first = log_time if first is None else first
        last = log_time
        count += 1
        state_count += topic == STATE
    return FileSummary(
        path.name,
        path.stat().st_size,
        None if first is None else _when(first),
        None if last is None else _when(last),
        count,
        state_count,
        read.complete,
    )


def cut(paths: Iterable[Path], since_ns: int, until_ns: int, out: Path) -> int:
    """Every message of `paths` logged in [since_ns, until_ns] into a new file `out` (its
    channels and schemas as recorded); returns how many. `out` must not exist."""
    written = 0
    with open(out, "xb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile=PROFILE, library=LIBRARY)
        ids: dict[str, int] = {}
        schema_ids: dict[tuple[str, str, bytes], int] = {}
        for path in paths:
            read = messages(path)
            for topic, log_time, data in read:
                if not since_ns <= log_time <= until_ns:
                    continue
                if topic not in ids:
                    channel = next(c for c in read.channels.values() if c.topic == topic)
                    schema = read.schemas[channel.schema_id]
                    key = (schema.name, schema.encoding, schema.data)
                    if key not in schema_ids:
                        schema_ids[key] = writer.register_schema(*key)
                    ids[topic] = writer.register_channel(
                        topic, channel.message_encoding, schema_ids[key]
                    )
                written += 1
                writer.add_message(
                    ids[topic], log_time=log_time, data=data, publish_time=log_time,
                    sequence=written,
                )  # fmt: skip
        writer.finish()
    return written


def _when(log_time_ns: int) -> datetime:
    return datetime.fromtimestamp(log_time_ns / 1e9, UTC)


__all__ = ["FileSummary", "Messages", "about", "cut", "messages", "states"]
