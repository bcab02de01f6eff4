"""The recordings folder: MCAP files rotated by size and age, kept within a total size.

`RecordingFiles` writes messages to the current file of `<data>/recordings/` with the
`mcap` library (chunked, zstd-compressed, indexed when closed cleanly). A new file starts
when the current one reaches `file_bytes` or `file_seconds`; then, while the folder holds
more than `max_bytes`, the oldest files go (never the current one), each said in the log.
Each file is whole in itself (its channels; `on_new_file` is told as each one starts), so
that Foxglove opens any one of them alone.

Each message is followed by a flush of the file's buffer (free unless the message closed a
chunk: the writer emits nothing in between): a chunk, once full, is on disk (in the
system's cache), so a recorder killed outright leaves a file readable up to its last chunk
(`app.recorder.read` reads such a file). Names sort by time:
`emma-20261224T231500.123Z.mcap`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import BinaryIO, NamedTuple

from mcap.writer import CompressionType, Writer

log = logging.getLogger("emma.recorder")

SUFFIX = ".mcap"
PROFILE = ""
"""MCAP's profile field: none of the well-known ones (ros1, ros2) fits."""
LIBRARY = "emma-station"
NAME_PATTERN = r"^emma-[0-9]{8}T[0-9]{6}\.[0-9]{3}Z\.mcap$"
"""A recording's file name (`file_name`: its UTC start), whole: nothing else is one."""


class Channel(NamedTuple):
    """A channel of the recording: its topic, message encoding and schema."""

    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes


def file_name(at: datetime) -> str:
    """The name of a recording started at `at` (UTC): it sorts by time."""
    stamp = at.astimezone(UTC).strftime("%Y%m%dT%H%M%S.%f")[:-3]
    return f"emma-{stamp}Z{SUFFIX}"


def recordings(folder: Path) -> list[Path]:
    """The recordings in `folder`, oldest first."""
    return sorted(folder.glob(f"emma-*{SUFFIX}")) if folder.is_dir() else []


class RecordingFiles:
    """The current recording file and its rotation (one writer: the recorder process).

    channels: what each file carries. max_bytes: the folder's cap; file_bytes and
    file_seconds: when a file is full. on_new_file(files, log_time_ns): called as each file
    starts, before its first message (logged at `log_time_ns`): what it writes comes first.
    chunk_bytes: MCAP's chunk size (what a crash loses at most). boundary: a full file
    gives way to a new one only before a message on this topic (the first of each state's
    messages: no state is split between two files); None: before any message. clock:
    seconds (for the age of a file; a test's fake).
    """

    def __init__(
        self,
        folder: Path,
        channels: tuple[Channel, ...],
        *,
        max_bytes: int,
        file_bytes: int,
        file_seconds: float,
        chunk_bytes: int = 1 << 20,
        on_new_file: Callable[[RecordingFiles, int], None] | None = None,
        boundary: str | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if max_bytes <= 0 or file_bytes <= 0 or file_seconds <= 0:
            raise ValueError("the recordings' cap, file size and file age must be positive")
        self.folder = folder
        self.channels = channels
        self.max_bytes = int(max_bytes)
        self.file_bytes = int(min(file_bytes, max_bytes))
        self.file_seconds = float(file_seconds)
        self.chunk_bytes = int(chunk_bytes)
        self._on_new_file = on_new_file
        self.boundary = boundary
        self._clock = clock
        self._stream: BinaryIO | None = None
        self._writer: Writer | None = None
        self._ids: dict[str, int] = {}
        self._started = 0.0
        self._sequence = 0
        self.path: Path | None = None
        """The file being written, or None."""
        self.removed: list[Path] = []
        """Every file removed to keep under the cap, oldest first."""
        folder.mkdir(parents=True, exist_ok=True)

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        """One message on `topic` (one of the channels) at `log_time_ns` (ns since the
        Unix epoch)."""
        if self._writer is None or (self.boundary in (None, topic) and self._full()):
            self._rotate(log_time_ns)
        self._add(topic, log_time_ns, data)

    @property
    def is_open(self) -> bool:
        """Whether a file is open (a message now goes into it, unless it is full and the
        message is on the boundary topic)."""
        return self._writer is not None

    def _add(self, topic: str, log_time_ns: int, data: bytes) -> None:
        assert self._writer is not None and self._stream is not None
        self._sequence += 1
        self._writer.add_message(
            self._ids[topic],
            log_time=log_time_ns,
            data=data,
            publish_time=log_time_ns,
            sequence=self._sequence,
        )
        self._stream.flush()

    def _full(self) -> bool:
        assert self._stream is not None
        return (
            self._stream.tell() >= self.file_bytes
            or self._clock() - self._started >= self.file_seconds
        )

    def _rotate(self, log_time_ns: int) -> None:
        self.close()
        path = self.folder / file_name(datetime.now(UTC))
        while path.exists():  # two files started in the same millisecond
            time.sleep(0.001)
            path = self.folder / file_name(datetime.now(UTC))
        self._stream = open(path, "xb")  # noqa: SIM115 (closed by close())
        self.path = path
        writer = Writer(self._stream, chunk_size=self.chunk_bytes, compression=CompressionType.ZSTD)
        writer.start(profile=PROFILE, library=LIBRARY)
        self._ids = {}
        for channel in self.channels:
            schema = writer.register_schema(
                channel.schema_name, channel.schema_encoding, channel.schema_data
            )
            self._ids[channel.topic] = writer.register_channel(
                channel.topic, channel.message_encoding, schema
            )
        self._writer = writer
        self._started = self._clock()
        self._keep_under_cap()
        if self._on_new_file is not None:
            self._on_new_file(self, log_time_ns)

    def _keep_under_cap(self) -> None:
        files = [p for p in recordings(self.folder) if p != self.path]
        total = sum(_size(p) for p in files) + self.file_bytes  # room for the new one
        for old in files:
            if total <= self.max_bytes:
                break
            size = _size(old)
            try:
                old.unlink()
            except OSError as error:
                log.warning("could not remove the old recording %s: %s", old.name, error)
                continue
            total -= size
            self.removed.append(old)
            log.warning(
                "removed the oldest recording %s (%.1f MB) to keep the recordings within "
                "%.2f GB (EMMA_RECORDING_MAX_GB)",
                old.name,
                size / 1e6,
                self.max_bytes / 1e9,
            )

    def close(self) -> None:
        """Finish the current file (its summary and indexes), if one is open."""
        writer, stream = self._writer, self._stream
        self._writer = self._stream = None
        if writer is not None:
            try:
                writer.finish()
            except OSError as error:
                log.warning("could not finish the recording %s: %s", self.path, error)
        if stream is not None:
            stream.close()


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


__all__ = ["NAME_PATTERN", "Channel", "RecordingFiles", "file_name", "recordings"]
