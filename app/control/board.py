"""The state board: shared memory where the controller's tick leaves its latest state.

One writer (the tick), any number of readers, and nobody ever waits for anybody: the
writer fills the slot it did not fill last time and then publishes its sequence number;
a reader copies the slot of the newest number and keeps the copy only if the slot's stamp
did not change meanwhile and its CRC matches (a torn read is retried, never returned).
With two slots a reader has a whole tick (20 ms) to copy one (it takes microseconds).

    board = StateBoard.create()                  # the station, before it spawns the process
    board.publish(b"...")                        # the controller's tick
    seq, data = board.latest()                   # anybody; (0, None) before the first
    board.beat(); board.heartbeats               # the station's heartbeat counter

The memory is a `multiprocessing` shared array, handed to the controller process when it
is spawned, so it outlives a controller process that dies: the station still reads the
last state a lost controller published.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import struct
import zlib
from typing import Any

_HEADER = struct.Struct("<QQ")  # sequence number of the newest slot, station heartbeats
_HEADER_SIZE = 64
_SLOT = struct.Struct("<QQI")  # stamp (the sequence number it holds, 0 while written), length, CRC
_SLOT_HEADER = 24
SLOT_BYTES = 256 * 1024
"""Room for one state (a pickled `ControllerState` takes about 2 to 20 kB)."""


class BoardFullError(ValueError):
    """A state larger than a slot."""


class StateBoard:
    """Two slots and a header in memory shared with the controller process."""

    def __init__(self, memory: Any) -> None:
        self.memory = memory
        self._view = memory_view(memory)
        self._written = 0

    @classmethod
    def create(cls) -> StateBoard:
        """A new, empty board (spawn-safe shared memory)."""
        context = multiprocessing.get_context("spawn")
        return cls(context.RawArray(ctypes.c_uint8, _HEADER_SIZE + 2 * SLOT_BYTES))

    # ------------------------------------------------------------------ the writer

    def publish(self, data: bytes) -> int:
        """Write `data` as the newest state; returns its sequence number. Never blocks."""
        if len(data) > SLOT_BYTES - _SLOT_HEADER:
            raise BoardFullError(
                f"a state of {len(data)} bytes does not fit a slot of {SLOT_BYTES} bytes"
            )
        seq = self._written = max(self._written, self.sequence) + 1
        at = _slot_offset(seq)
        view = self._view
        _SLOT.pack_into(view, at, 0, 0, 0)
        view[at + _SLOT_HEADER : at + _SLOT_HEADER + len(data)] = data
        _SLOT.pack_into(view, at, seq, len(data), zlib.crc32(data))
        struct.pack_into("<Q", view, 0, seq)
        return seq

    # ------------------------------------------------------------------ readers

    @property
    def sequence(self) -> int:
        """The sequence number of the newest state (0: none yet)."""
        return int(struct.unpack_from("<Q", self._view, 0)[0])

    def latest(self, *, attempts: int = 8) -> tuple[int, bytes | None]:
        """The newest state's number and bytes; (0, None) before the first state."""
        view = self._view
        for _ in range(attempts):
            seq = self.sequence
            if seq == 0:
                return 0, None
            at = _slot_offset(seq)
            stamp, length, crc = _SLOT.unpack_from(view, at)
            if stamp != seq or length > SLOT_BYTES - _SLOT_HEADER:
                continue  # the writer has moved on twice: read the newer one
            data = bytes(view[at + _SLOT_HEADER : at + _SLOT_HEADER + length])
            if _SLOT.unpack_from(view, at)[0] == seq and zlib.crc32(data) == crc:
                return seq, data
        return 0, None

    # ------------------------------------------------------------------ the heartbeat

    def beat(self) -> None:
        """The station is alive (one writer: the station's heartbeat thread)."""
        struct.pack_into("<Q", self._view, 8, self.heartbeats + 1)

    @property
    def heartbeats(self) -> int:
        """How many times the station has beaten."""
        return int(struct.unpack_from("<Q", self._view, 8)[0])


def memory_view(memory: Any) -> memoryview:
    """A byte view of a ctypes shared array."""
    return memoryview(memory).cast("B")


def _slot_offset(seq: int) -> int:
    return _HEADER_SIZE + (seq % 2) * SLOT_BYTES


__all__ = ["SLOT_BYTES", "BoardFullError", "StateBoard"]
