"""A latest-value mailbox: hands states to one callback on its own thread.

The publisher's `put` never waits for the callback: a slow callback skips values and only
ever sees the newest one. The controller feeds its subscribers through these, and so does
the station's view of a controller in another process.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Generic, TypeVar

log = logging.getLogger(__name__)

T = TypeVar("T")


class Mailbox(Generic[T]):
    """One subscriber's latest-value slot and the thread that calls it back."""

    def __init__(self, callback: Callable[[T], object], *, name: str = "emma-state") -> None:
        self._callback = callback
        self._condition = threading.Condition()
        self._pending: T | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def put(self, value: T) -> None:
        """Replace the pending value (the callback gets the newest); never blocks long."""
        with self._condition:
            self._pending = value
            self._condition.notify()

    def close(self) -> None:
        """Stop the thread (joined unless called from the callback itself)."""
        with self._condition:
            self._closed = True
            self._condition.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=1.0)

    def _run(self) -> None:
        while True:
            with self._condition:
                while self._pending is None and not self._closed:
                    self._condition.wait()
                if self._closed:
                    return
                value, self._pending = self._pending, None
            if value is None:
                continue
            try:
                self._callback(value)
            except Exception:
                log.exception("a subscriber raised; it stays subscribed")


__all__ = ["Mailbox"]
