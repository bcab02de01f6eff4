"""The browser's side of a proxied websocket, read frame by frame (RFC 6455 section 5).

The door passes the bytes on unchanged; it reads them to refuse a message larger than the
UI ever sends (`limit_bytes`: the connection is closed before the rest is read) and to
hand each small whole message to `inspect` (the e-stop button's lane). A client's frames
are masked; the door unmasks a copy only of what it inspects.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

INSPECT_BYTES = 4096
"""Messages up to this size are handed to the inspector (a button press is ~100 bytes)."""


class MessageTooBigError(Exception):
    """A client's message over the limit."""


class ClientFrames:
    """Feed the client's bytes in order; raises `MessageTooBigError` past the limit."""

    def __init__(self, limit_bytes: int, inspect: Callable[[int, bytes], None] | None) -> None:
        self._limit = limit_bytes
        self._inspect = inspect
        self._buffer = bytearray()
        self._need_header = True
        self._payload_left = 0
        self._mask = b""
        self._masked_offset = 0
        self._opcode = 0
        self._message_size = 0
        self._keep: bytearray | None = None

    def feed(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            if self._need_header:
                before = len(self._buffer)
                take = min(len(view), 14 - before)
                self._buffer += view[:take]
                consumed = self._header()
                if consumed is None:
                    view = view[take:]
                    continue
                self._buffer.clear()
                view = view[consumed - before :]
                continue
            take = min(len(view), self._payload_left)
            self._payload(view[:take])
            view = view[take:]

    def _header(self) -> int | None:
        """Parse a frame header from the buffer: its length, or None if incomplete."""
        buffer = self._buffer
        if len(buffer) < 2:
            return None
        first, second = buffer[0], buffer[1]
        length = second & 0x7F
        offset = 2
        if length == 126:
            if len(buffer) < 4:
                return None
            length = struct.unpack_from("!H", buffer, 2)[0]
            offset = 4
        elif length == 127:
            if len(buffer) < 10:
                return None
            length = struct.unpack_from("!Q", buffer, 2)[0]
            offset = 10
        masked = bool(second & 0x80)
        if masked:
            if len(buffer) < offset + 4:
                return None
            self._mask = bytes(buffer[offset : offset + 4])
            offset += 4
        else:
            self._mask = b""
        opcode = first & 0x0F
        final = bool(first & 0x80)
        if opcode in (0x1, 0x2):  # a new message
            self._opcode = opcode
            self._message_size = 0
            self._keep = bytearray()
        if opcode < 0x8:  # data or continuation: counts towards the message
            self._message_size += length
            if self._message_size > self._limit:
                raise MessageTooBigError(
                    f"a message of over {self._message_size} bytes (the limit is {self._limit})"
                )
        self._final = final
        self._control = opcode >= 0x8
        self._payload_left = length
        self._masked_offset = 0
        self._need_header = False
        if length == 0:
            self._end_frame()
        return offset

    def _payload(self, chunk: memoryview) -> None:
        self._payload_left -= len(chunk)
        keep = self._keep
        if not self._control and keep is not None:
            if self._message_size <= INSPECT_BYTES and self._inspect is not None:
                keep += self._unmask(bytes(chunk))
            else:
                self._keep = None
        self._masked_offset += len(chunk)
        if self._payload_left == 0:
            self._end_frame()

    def _unmask(self, data: bytes) -> bytes:
        if not self._mask:
            return data
        start = self._masked_offset % 4
        mask = (self._mask[start:] + self._mask[:start]) * (len(data) // 4 + 1)
        return bytes(a ^ b for a, b in zip(data, mask, strict=False))

    def _end_frame(self) -> None:
        self._need_header = True
        if self._control or not self._final:
            return
        keep, self._keep = self._keep, None
        if keep is not None and self._inspect is not None:
            self._inspect(self._opcode, bytes(keep))
