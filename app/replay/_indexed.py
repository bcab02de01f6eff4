"""An MCAP file read by position: where each message of a channel lies, and the message there.

A recording closed cleanly ends with its summary: the chunk indexes (where each chunk
starts, its time range) and, after each chunk, a message index per channel (each message's
log time and offset in the chunk once decompressed). `IndexedFile` reads those indexes
alone, never a chunk, to list a channel's messages (`positions`); `message` then reads the
one chunk a message lies in (decompressed once and kept among the last few read), so that
a seek costs one chunk whatever the length of the file.

    with IndexedFile(path) as file:          # NoSummaryError: a killed recorder's file
        where = file.positions("/emma/state")  # log times (N,) ns, chunk (N,), offset (N,)
        file.message(where.chunk[k], where.offset[k])   # the message's bytes
"""

from __future__ import annotations

import struct
import threading
from collections import OrderedDict
from pathlib import Path
from types import TracebackType
from typing import BinaryIO, NamedTuple

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader, make_reader
from mcap.records import Chunk, ChunkIndex
from mcap.stream_reader import get_chunk_data_stream

RECORD_HEAD = struct.Struct("<BQ")
"""Every MCAP record starts with its opcode (1 byte) and its length (8 bytes)."""
MESSAGE_HEAD = struct.Struct("<HIQQ")
"""A message's fields before its data: channel id, sequence, log time, publish time."""
INDEX_HEAD = struct.Struct("<HI")
"""A message index's fields before its entries: channel id, entries' length in bytes."""
CHUNKS_KEPT = 8
"""Decompressed chunks kept (about 1 MB each): playback reads on through one chunk."""

UNREADABLE = (McapError, struct.error, EOFError, ValueError, OSError)
"""What reading a file that is not (or no longer) whole MCAP raises."""


class NoSummaryError(Exception):
    """The file has no summary or no index (its recorder was killed): scan it instead."""


class Positions(NamedTuple):
    """Where a channel's messages lie, in log-time order (ties in the order written).

    log_time_ns: (N,) int64 ns since the epoch; chunk: (N,) the chunk each lies in (an index
    into the file's chunks); offset: (N,) its offset in that chunk, decompressed.
    """

    log_time_ns: np.ndarray
    chunk: np.ndarray
    offset: np.ndarray


class IndexedFile:
    """A whole MCAP file's indexes; `message` is safe to call from any thread."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._stream: BinaryIO = open(path, "rb")  # noqa: SIM115 (closed by close())
        self._lock = threading.Lock()
        self._chunks: OrderedDict[int, bytes] = OrderedDict()
        self.chunks_read = 0
        """Chunks read from the file so far (each read once while it is kept)."""
        try:
            reader = make_reader(self._stream)
            summary = reader.get_summary() if isinstance(reader, SeekingReader) else None
        except UNREADABLE as error:
            self.close()
            raise NoSummaryError(f"{path.name}: no summary ({error})") from None
        messages = summary.statistics.message_count if summary and summary.statistics else None
        if summary is None or (not summary.chunk_indexes and messages != 0):
            self.close()  # no summary, or messages outside chunks: no index to read
            raise NoSummaryError(f"{path.name}: no summary")
        self.chunk_indexes: list[ChunkIndex] = sorted(
            summary.chunk_indexes, key=lambda c: c.chunk_start_offset
        )
        if any(not c.message_index_offsets for c in self.chunk_indexes if c.uncompressed_size):
            self.close()
            raise NoSummaryError(f"{path.name}: chunks without message indexes")
        self.channels: dict[str, int] = {c.topic: c.id for c in summary.channels.values()}
        """Each topic's channel id."""
        self._indexes: list[bytes] | None = None

    def __enter__(self) -> IndexedFile:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        self._stream.close()
        self._chunks.clear()

    def positions(self, topic: str) -> Positions:
        """Where every message on `topic` lies (none if the file has no such channel)."""
        channel = self.channels.get(topic)
        times: list[np.ndarray] = []
        chunks: list[np.ndarray] = []
        offsets: list[np.ndarray] = []
        with self._lock:
            blocks = self._index_blocks()
        for k, (chunk, block) in enumerate(zip(self.chunk_indexes, blocks, strict=True)):
            start = chunk.message_index_offsets.get(channel) if channel is not None else None
            if start is None:
                continue
            entries = _index_entries(block, start - _index_block_start(chunk))
            times.append(entries[:, 0].astype(np.int64))
            offsets.append(entries[:, 1].astype(np.int64))
            chunks.append(np.full(len(entries), k, dtype=np.int64))
        if not times:
            empty = np.zeros(0, dtype=np.int64)
            return Positions(empty, empty.copy(), empty.copy())
        time_ns = np.concatenate(times)
        order = np.argsort(time_ns, kind="stable")
        return Positions(
            time_ns[order], np.concatenate(chunks)[order], np.concatenate(offsets)[order]
        )

    def message(self, chunk: int, offset: int) -> bytes:
        """The data of the message at `offset` of chunk `chunk` (from `positions`)."""
        with self._lock:
            records = self._chunk(int(chunk))
        opcode, length = RECORD_HEAD.unpack_from(records, offset)
        if opcode != Opcode.MESSAGE:
            raise ValueError(f"{self.path.name}: no message at {offset} of chunk {chunk}")
        start = offset + RECORD_HEAD.size + MESSAGE_HEAD.size
        return records[start : offset + RECORD_HEAD.size + length]

    def _chunk(self, k: int) -> bytes:
        records = self._chunks.get(k)
        if records is not None:
            self._chunks.move_to_end(k)
            return records
        self._stream.seek(self.chunk_indexes[k].chunk_start_offset + RECORD_HEAD.size)
        chunk = Chunk.read(ReadDataStream(self._stream))
        stream, length = get_chunk_data_stream(chunk, validate_crc=True)
        records = stream.read(length)
        self.chunks_read += 1
        self._chunks[k] = records
        while len(self._chunks) > CHUNKS_KEPT:
            self._chunks.popitem(last=False)
        return records

    def _index_blocks(self) -> list[bytes]:
        """Each chunk's message indexes as written after it (one read a chunk)."""
        if self._indexes is None:
            blocks = []
            for chunk in self.chunk_indexes:
                self._stream.seek(_index_block_start(chunk))
                blocks.append(self._stream.read(chunk.message_index_length))
            self._indexes = blocks
        return self._indexes


def _index_block_start(chunk: ChunkIndex) -> int:
    return chunk.chunk_start_offset + chunk.chunk_length


def _index_entries(block: bytes, at: int) -> np.ndarray:
    """The (log time, offset) entries (M, 2) uint64 of the message index at `at` of `block`."""
    opcode, _ = RECORD_HEAD.unpack_from(block, at)
    if opcode != Opcode.MESSAGE_INDEX:
        raise ValueError(f"no message index at {at}")
    _, size = INDEX_HEAD.unpack_from(block, at + RECORD_HEAD.size)
    start = at + RECORD_HEAD.size + INDEX_HEAD.size
    return np.frombuffer(block, dtype="<u8", count=size // 8, offset=start).reshape(-1, 2)


__all__ = ["CHUNKS_KEPT", "IndexedFile", "NoSummaryError", "Positions"]
