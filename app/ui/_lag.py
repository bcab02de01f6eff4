"""How late the station itself runs, so that a browser is never blamed for it.

The operator's page proves it is alive by answering round trips (`app.ui._probe`). On a
loaded machine an answer can come late because the *station* was late: its threads woke
late, or the event loop that carries the round trip was busy. `LagMeter` measures that,
every `period_s`: how much later than asked its own thread woke, and how long a callback
posted to each watched event loop waited to run. Their larger, beyond `slack_s`, is the
station's lateness in that period; `late_s` is the running total, so that

    browser_silence = (now - last_answer) - (meter.late_s - late_s_at_last_answer)

counts only the silence that is the browser's.
"""

from __future__ import annotations

import asyncio
import threading
import time

PERIOD_S = 0.05
SLACK_S = 0.005
"""Lateness below this is a thread's or a loop's ordinary jitter, not counted."""


class LagMeter:
    """The station's lateness, measured on its own thread and on the watched loops."""

    def __init__(self, *, period_s: float = PERIOD_S, slack_s: float = SLACK_S) -> None:
        self._period_s = period_s
        self._slack_s = slack_s
        self._loops: list[asyncio.AbstractEventLoop] = []
        self._lock = threading.Lock()
        self._late_s = 0.0
        self.worst_s = 0.0
        """The worst lateness of one period so far."""
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._run, name="emma-lag", daemon=True)
        self._thread.start()

    @property
    def late_s(self) -> float:
        """Seconds the station has run late since the meter started (a running total)."""
        with self._lock:
            return self._late_s

    def watch(self, loop: asyncio.AbstractEventLoop) -> None:
        """Also measure how long a callback waits on `loop` (viser's, the gateway's)."""
        with self._lock:
            if loop not in self._loops:
                self._loops.append(loop)

    def stop(self) -> None:
        self._stopped.set()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        due = time.monotonic() + self._period_s
        while not self._stopped.wait(max(0.0, due - time.monotonic())):
            woke = time.monotonic()
            late = woke - due  # how much later than asked this thread ran
            with self._lock:
                loops = [loop for loop in self._loops if not loop.is_closed()]
            ran: list[threading.Event] = []
            for loop in loops:
                event = threading.Event()
                try:
                    loop.call_soon_threadsafe(event.set)
                except RuntimeError:
                    continue
                ran.append(event)
            for event in ran:
                # A loop busier than the period is counted up to it here, the rest in the
                # periods that follow (this thread waits for it meanwhile).
                event.wait(self._period_s * 10)
            waited = time.monotonic() - woke
            lateness = max(late, waited) - self._slack_s
            if lateness > 0:
                with self._lock:
                    self._late_s += lateness
                    self.worst_s = max(self.worst_s, lateness)
            due = max(due + self._period_s, time.monotonic())
