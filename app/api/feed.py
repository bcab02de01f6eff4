"""The controller's state for REST clients, serialised once per tick and shared.

`StateFeed.latest()` returns the JSON of the newest state, building it only when the tick
has moved on since the last build: fifty clients polling `GET /state` in the same tick
share one serialisation. `StateFeed.next_after(tick)` waits (on the event loop, woken by
the controller's own subscription, not by polling) for the first state after a tick: the
`GET /state/stream` readers send each state as soon as it is published.
"""

from __future__ import annotations

import asyncio
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

from app.api.convert import state_out
from app.errors import ControllerUnavailableError

if TYPE_CHECKING:
    from collections.abc import Callable

    from app.station import Station


STREAM_POLL_S = 0.5
"""How often an idle event stream looks whether the station is shutting down."""


@dataclass(frozen=True)
class FeedItem:
    tick: int
    time_s: float
    """The controller's clock at the tick (s)."""
    json: bytes
    """The state as `StateOut` JSON."""


class StateFeed:
    """The newest state's JSON (`StateOut`), one serialisation per tick."""

    def __init__(self, station: Station) -> None:
        self._station = station
        self._lock = threading.Lock()
        self._key: tuple[int, float, str] | None = None
        self._item = FeedItem(-1, 0.0, b"")
        self.builds = 0
        """How many times a state was serialised (for the benchmark)."""
        self._loop: asyncio.AbstractEventLoop | None = None
        self._published: asyncio.Future[None] | None = None
        self._unsubscribe: Callable[[], None] | None = None

    def latest(self) -> FeedItem:
        """The newest state; `ControllerUnavailableError` while the controller is lost or
        restarting (its last state is not the arm's now)."""
        controller = self._station.controller
        health = controller.health()
        if health.status in ("lost", "restarting"):
            raise ControllerUnavailableError(
                f"the controller is {health.status} ({health.last_loss}): its last state is "
                "not the arm's now; it comes back stopped with the e-stop latched"
            )
        state = controller.state
        # The tick alone does not name a state: a restarted controller counts from 0.
        key = (state.tick, state.time_s, self._station.active_table.name)
        with self._lock:
            if key != self._key:
                body = state_out(self._station, state=state).model_dump_json().encode()
                self._item = FeedItem(state.tick, state.time_s, body)
                self._key = key
                self.builds += 1
            return self._item

    async def next_after(self, tick: int, *, timeout_s: float) -> FeedItem | None:
        """The newest state once its tick is not `tick`; None after `timeout_s` without one."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while True:
            published = self._follow()
            item = self.latest()
            if item.tick != tick:
                return item
            left = deadline - loop.time()
            if left <= 0:
                return None
            await asyncio.wait({published}, timeout=left)

    def close(self) -> None:
        """Stop following the controller."""
        if self._unsubscribe is not None:
            self._unsubscribe()
            self._unsubscribe = None

    def _follow(self) -> asyncio.Future[None]:
        """The future the next published state resolves, on the running loop (subscribing
        on first use; again if another loop serves the streams now, as in tests)."""
        loop = asyncio.get_running_loop()
        if self._published is None or self._loop is not loop:
            self.close()
            self._loop = loop
            self._published = loop.create_future()
            self._unsubscribe = self._station.controller.subscribe(self._on_state)
        return self._published

    def _on_state(self, state: object) -> None:
        # The controller's subscriber thread: hand over to the loop, one call per tick.
        loop = self._loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(self._wake)

    def _wake(self) -> None:
        published = self._published
        assert self._loop is not None
        self._published = self._loop.create_future()
        if published is not None and not published.done():
            published.set_result(None)
