"""Listeners of one kind of event: subscribe (returns unsubscribe) and notify, thread-safe."""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class Listeners(Generic[T]):
    """Callbacks `listener(value)`, called in the notifying thread outside the lock.

    A listener that raises is reported on stderr and does not stop the others, nor the
    notifier (a job runner, a table activation).
    """

    def __init__(self, what: str) -> None:
        self._what = what
        self._lock = threading.Lock()
        self._listeners: list[Callable[[T], object]] = []

    def subscribe(self, listener: Callable[[T], object]) -> Callable[[], None]:
        """Call `listener(value)` on every `notify`; returns `unsubscribe` (idempotent)."""
        with self._lock:
            self._listeners.append(listener)

        def unsubscribe() -> None:
            with self._lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return unsubscribe

    def notify(self, value: T) -> None:
        with self._lock:
            listeners = list(self._listeners)
        for listener in listeners:
            try:
                listener(value)
            except Exception as error:  # one listener's bug must not stop the notifier
                print(f"emma: a {self._what} listener failed: {error!r}", file=sys.stderr)
