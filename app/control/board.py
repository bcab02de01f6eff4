"""The state board: shared memory where the controller's tick leaves its latest states.

One writer (the tick), any number of readers, and nobody ever waits for anybody: the
writer fills the slot after the one it filled last (state `seq` goes to slot `seq %
slots`) and then publishes its sequence number; a reader copies a slot and keeps the copy
only if the slot's stamp did not change meanwhile and its CRC matches (a torn read is
retried or refused, never returned). With two slots (the station's board) a reader has a
whole tick (20 ms) to copy the newest (it takes microseconds); with many (the flight
recorder's ring) a reader that reads every state in turn may fall behind by that many
ticks before it loses one, and then knows how many it lost.

    board = StateBoard.create()                  # the station, before it spawns the process
    board.publish(b"...")                        # the controller's tick
    seq, data = board.latest()                   # anybody; (0, None) before the first
    data = board.read(seq)                       # state `seq`, or None once overwritten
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
_LAYOUT = struct.Struct("<QQ")  # at offset 16: the number of slots and each one's bytes
_HEADER_SIZE = 64
_SLOT = struct.Struct("<QQI")  # stamp (the sequence number it holds, 0 while written), length, CRC
_SLOT_HEADER = 24
SLOT_BYTES = 256 * 1024
"""Room for one state on the station's board (a pickled `ControllerState` takes about 2 to
20 kB; a long path preview more)."""


RING_SLOTS = 512
"""States the flight recorder's ring holds (`app.recorder`): 10 s at 50 Hz."""
RING_SLOT_BYTES = 64 * 1024
"""Room for one state in the ring (a state with a path preview too long for it goes in
without the preview)."""


class BoardFullError(ValueError):
    """A state larger than a slot."""


class StateBoard:
    """Two slots and a header in memory shared with the controller process."""

    def __init__(self, memory: Any) -> None:
        self.memory = memory
        self._view = memory_view(memory)
        self._written = 0
        self.slots, self.slot_bytes = _LAYOUT.unpack_from(self._view, 16)
        if self.slots < 2 or len(self._view) < _HEADER_SIZE + self.slots * self.slot_bytes:
            raise ValueError("not a state board: its layout is missing or does not fit")

    @classmethod
    def create(cls, *, slots: int = 2, slot_bytes: int = SLOT_BYTES) -> StateBoard:
        """A new, empty board of `slots` slots of `slot_bytes` (spawn-safe shared memory)."""
        if slots < 2 or slot_bytes <= _SLOT_HEADER:
            raise ValueError(f"a board needs 2 slots or more of over {_SLOT_HEADER} bytes")
        context = multiprocessing.get_context("spawn")
        memory = context.RawArray(ctypes.c_uint8, _HEADER_SIZE + slots * slot_bytes)
        _LAYOUT.pack_into(memory_view(memory), 16, slots, slot_bytes)
        return cls(memory)

    @classmethod
    def create_ring(cls) -> StateBoard:
        """The ring the tick publishes every state into for the flight recorder."""
        return cls.create(slots=RING_SLOTS, slot_bytes=RING_SLOT_BYTES)

    # ------------------------------------------------------------------ the writer

    def publish(self, data: bytes) -> int:
        """Write `data` as the newest state; returns its sequence number. Never blocks."""
        if len(data) > self.slot_bytes - _SLOT_HEADER:
            raise BoardFullError(
                f"a state of {len(data)} bytes does not fit a slot of {self.slot_bytes} bytes"
            )
        seq = self._written = max(self._written, self.sequence) + 1
        at = self._offset(seq)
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
        for _ in range(attempts):
            seq = self.sequence
            if seq == 0:
                return 0, None
            data = self.read(seq)
            if data is not None:
                return seq, data
            # the writer has moved on round the slots meanwhile: read the newer one
        return 0, None

    def read(self, seq: int) -> bytes | None:
        """State `seq`'s bytes, or None if its slot holds another one now (overwritten, or
        not written yet) or was torn while copied."""
        view = self._view
        at = self._offset(seq)
        stamp, length, crc = _SLOT.unpack_from(view, at)
        if stamp != seq or length > self.slot_bytes - _SLOT_HEADER:
            return None
        data = bytes(view[at + _SLOT_HEADER : at + _SLOT_HEADER + length])
        if _SLOT.unpack_from(view, at)[0] == seq and zlib.crc32(data) == crc:
            return data
        return None

    def _offset(self, seq: int) -> int:
        return _HEADER_SIZE + (seq % self.slots) * self.slot_bytes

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


__all__ = ["RING_SLOTS", "RING_SLOT_BYTES", "SLOT_BYTES", "BoardFullError", "StateBoard"]
