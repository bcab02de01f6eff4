"""Where a replay is in its recording, whether it plays, and how fast.

Playing, time moves at `speed` times the wall clock's: `advance()` (the playback thread
calls it once a frame) adds speed x the wall time since the last call, and stops at the end
of the recording. A seek or a step sets the time; playing goes on from there.

    head = Playhead(start_ns, end_ns)
    head.play(); head.set_speed(10.0)
    head.advance()        # the time now, ns since the epoch
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

SPEEDS: tuple[float, ...] = (0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0)
"""The speeds the timeline offers (x real time)."""
MIN_SPEED, MAX_SPEED = SPEEDS[0], SPEEDS[-1]


class Playhead:
    """The replay's time in [start_ns, end_ns]; safe to use from any thread.

    clock: seconds, monotonic (a test's fake).
    """

    def __init__(
        self, start_ns: int, end_ns: int, *, clock: Callable[[], float] = time.monotonic
    ) -> None:
        if end_ns < start_ns:
            raise ValueError(f"a recording ends ({end_ns} ns) before it starts ({start_ns} ns)")
        self.start_ns = int(start_ns)
        self.end_ns = int(end_ns)
        self._clock = clock
        self._lock = threading.Lock()
        # Since the start, as a float: ns since the epoch (1.8e18) are past a float's
        # exact integers (2^53), an hour's (3.6e12) far within them.
        self._since_ns = 0.0
        self._span_ns = float(self.end_ns - self.start_ns)
        self._playing = False
        self._speed = 1.0
        self._last_s = clock()

    @property
    def time_ns(self) -> int:
        with self._lock:
            return self._now()

    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def speed(self) -> float:
        return self._speed

    def seek(self, t_ns: int) -> int:
        """Go to `t_ns` (held within the recording); the time now."""
        with self._lock:
            self._since_ns = float(min(max(int(t_ns) - self.start_ns, 0), self._span_ns))
            self._last_s = self._clock()
            return self._now()

    def play(self) -> None:
        """Play on from here (from the start, at the end)."""
        with self._lock:
            if self._since_ns >= self._span_ns:
                self._since_ns = 0.0
            self._last_s = self._clock()
            self._playing = True

    def pause(self) -> None:
        with self._lock:
            self._advance()
            self._playing = False

    def set_speed(self, speed: float) -> None:
        """Play at `speed` x real time (0.1 to 10)."""
        if not MIN_SPEED <= speed <= MAX_SPEED:
            raise ValueError(
                f"speed {speed:g}: the replay plays at {MIN_SPEED:g}x to {MAX_SPEED:g}x"
            )
        with self._lock:
            self._advance()  # what has played so far, at the old speed
            self._speed = float(speed)

    def advance(self) -> int:
        """Move on by speed x the wall time since the last call (while playing); the time
        now. Playing stops at the end."""
        with self._lock:
            self._advance()
            return self._now()

    def _now(self) -> int:
        return self.start_ns + round(self._since_ns)

    def _advance(self) -> None:
        now = self._clock()
        if self._playing:
            self._since_ns += self._speed * (now - self._last_s) * 1e9
            if self._since_ns >= self._span_ns:
                self._since_ns = self._span_ns
                self._playing = False
        self._last_s = now


__all__ = ["MAX_SPEED", "MIN_SPEED", "SPEEDS", "Playhead"]
