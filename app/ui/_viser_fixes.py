"""A fix of viser 1.1's message buffer, applied before the UI's server is made.

viser's `AsyncMessageBuffer.push` sets its `asyncio.Event` from whatever thread queues a
message (the UI thread, viser's callback threads), then again from the event loop. But
`asyncio.Event.set` is not thread-safe: it walks the event's waiters while the loop may be
adding one, and under websocket churn (browsers connecting and leaving while the arm
moves) the UI's update failed with "RuntimeError: deque mutated during iteration". Here
a set from another thread only raises the flag; the loop's own set, which viser always
schedules (`call_soon_threadsafe`), wakes the waiters, from a copy of their list.
"""

from __future__ import annotations

import asyncio


class LoopSafeEvent(asyncio.Event):
    """An `asyncio.Event` that any thread may set; only its loop wakes its waiters."""

    def set(self) -> None:
        self._value = True
        loop = getattr(self, "_loop", None)
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            return  # another thread: the loop's own set follows and wakes them
        if loop is not None and running is not loop:
            return
        for waiter in tuple(self._waiters):
            if not waiter.done():
                waiter.set_result(True)


def apply() -> None:
    """Give every viser message buffer made from now on a `LoopSafeEvent`."""
    import dataclasses

    from viser.infra import _async_message_buffer as buffers

    cls = buffers.AsyncMessageBuffer
    if getattr(cls, "_emma_loop_safe", False):
        return
    original = cls.__init__

    def init(self: object, *args: object, **kwargs: object) -> None:
        original(self, *args, **kwargs)  # type: ignore[arg-type]
        self.message_event = LoopSafeEvent()  # type: ignore[attr-defined]

    cls.__init__ = init  # type: ignore[method-assign]
    cls._emma_loop_safe = True  # type: ignore[attr-defined]
    assert any(f.name == "message_event" for f in dataclasses.fields(cls))
