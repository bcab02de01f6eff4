"""Clocks for the controller: the `Clock` protocol, the monotonic real clock, a fake one.

The controller reads time only through a clock, so tests replace it with `FakeClock` and
nothing depends on how fast the machine is: `FakeClock.sleep_until` moves time forward at
once instead of waiting.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol

from emma.errors import ConfigurationError


class Clock(Protocol):
    """A source of monotonic time in seconds, and a way to wait for a moment of it."""

    def now(self) -> float:
        """Seconds on a monotonic scale (the origin is arbitrary)."""
        ...

    def sleep_until(self, t: float) -> None:
        """Return at `now() >= t` (at once if that moment has passed)."""
        ...


class RealClock:
    """The machine's monotonic clock (`time.monotonic`)."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t: float) -> None:
        delay = t - time.monotonic()
        if delay > 0:
            time.sleep(delay)


class FakeClock:
    """A clock that moves only when told: `advance(dt)`, or `sleep_until(t)` (instant).

    Thread-safe, so a test may read it from another thread while a controller runs on it.
    """

    def __init__(self, start_s: float = 0.0) -> None:
        self._t = float(start_s)
        self._lock = threading.Lock()

    def now(self) -> float:
        with self._lock:
            return self._t

    def advance(self, dt: float) -> float:
        """Move time forward by `dt` seconds (>= 0); returns the new time."""
        if not dt >= 0:
            raise ConfigurationError(f"a clock only moves forward; got dt = {dt} s")
        with self._lock:
            self._t += dt
            return self._t

    def sleep_until(self, t: float) -> None:
        with self._lock:
            self._t = max(self._t, float(t))
