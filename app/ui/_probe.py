"""Is the operator's page alive? A round trip that the page's own JavaScript must answer.

viser 1.1.1 sends nothing on its own from an open page that has frozen: its websocket lives
in a Web Worker (the worker, and the browser's network stack that answers websocket pings,
keep running while the page's main thread is stuck), the camera is sent only when it
moves, and GUI values only when a person changes them. What viser does offer is
`client.local_storage.get_item`: a request that the page's message handler answers on its
main thread, in the first frame it draws (or at once in a hidden tab). An answer therefore
proves that the page runs and draws; `client.get_render` would prove the same at the cost
of a picture.

`LivenessProbe` sends such a request every `period_s` without waiting for the answers
(up to `max_in_flight` at once); each answer calls `on_answer`. The UI counts the holder's
page alive while its own silence (the station's own lateness, `app.ui._lag`, not counted)
stays under `operator_timeout_s`, heartbeats the controller for it meanwhile, and stops
the arm itself when it does not; the controller's own watchdog is the backstop.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Protocol

PROBE_KEY = "emma-probe"
"""The localStorage key read by the probe (absent: the answer is null, which is fine)."""


class ProbeTarget(Protocol):
    """What a probe asks: one round trip to the page, raising on no answer."""

    def __call__(self, *, timeout_s: float) -> None: ...


def viser_round_trip(client: object) -> ProbeTarget | None:
    """The page round trip of a viser client (`local_storage.get_item`), or None when this
    viser has no such request."""
    storage = getattr(client, "local_storage", None)
    get_item = getattr(storage, "get_item", None)
    if get_item is None:
        return None

    def round_trip(*, timeout_s: float) -> None:
        get_item(PROBE_KEY, timeout=timeout_s)

    return round_trip


class LivenessProbe:
    """Round trips to one page, `period_s` apart, each answered within `timeout_s` or lost.

    on_answer(rtt_s) runs in a probe thread for each answer. `stop()` ends the probing;
    answers still on their way are dropped.
    """

    def __init__(
        self,
        round_trip: ProbeTarget,
        *,
        on_answer: Callable[[float], None],
        period_s: float = 0.25,
        timeout_s: float = 1.0,
        max_in_flight: int = 4,
    ) -> None:
        if not (0.0 < period_s < timeout_s):
            raise ValueError(f"need 0 < period_s < timeout_s, got {period_s} and {timeout_s}")
        self._round_trip = round_trip
        self._on_answer = on_answer
        self._period_s = period_s
        self._timeout_s = timeout_s
        self._in_flight = threading.BoundedSemaphore(max_in_flight)
        self._stopped = threading.Event()
        self._pool = ThreadPoolExecutor(max_workers=max_in_flight, thread_name_prefix="emma-probe")
        self._thread = threading.Thread(target=self._run, name="emma-probe-clock", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stopped.set()
        self._thread.join(timeout=2.0)
        self._pool.shutdown(wait=False, cancel_futures=True)

    def _run(self) -> None:
        next_s = time.monotonic()
        while not self._stopped.is_set():
            # A page silent long enough to use every slot gets no more requests than that.
            if self._in_flight.acquire(blocking=False):
                try:
                    self._pool.submit(self._probe)
                except RuntimeError:  # shut down meanwhile
                    self._in_flight.release()
                    return
            # Keep the pace; after a stall (a starved thread), start again from now.
            next_s = max(next_s + self._period_s, time.monotonic())
            self._stopped.wait(next_s - time.monotonic())

    def _probe(self) -> None:
        try:
            start = time.monotonic()
            try:
                self._round_trip(timeout_s=self._timeout_s)
            except (TimeoutError, RuntimeError):
                return  # no answer in time, or the page went away: silence
            if not self._stopped.is_set():
                self._on_answer(time.monotonic() - start)
        finally:
            self._in_flight.release()
