"""The controller's state for REST clients, serialised once per tick and shared.

`StateFeed.latest()` returns the JSON of the newest state, building it only when the tick
has moved on since the last build: fifty clients polling `GET /state` in the same tick
share one serialisation. `GET /state/stream` (server-sent events) reads the same bytes at
the rate a client asks for (up to the tick rate).
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

from app.api.convert import state_out

if TYPE_CHECKING:
    from app.station import Station


class StateFeed:
    """The newest state's JSON (`StateOut`), one serialisation per tick."""

    def __init__(self, station: Station) -> None:
        self._station = station
        self._lock = threading.Lock()
        self._key: tuple[int, float, str] | None = None
        self._json = b""
        self.builds = 0
        """How many times a state was serialised (for the benchmark)."""

    def latest(self) -> tuple[int, bytes]:
        """(tick, JSON) of the newest state."""
        state = self._station.controller.state
        # The tick alone does not name a state: a restarted controller counts from 0.
        key = (state.tick, state.time_s, self._station.active_table.name)
        with self._lock:
            if key != self._key:
                self._json = state_out(self._station, state=state).model_dump_json().encode()
                self._key = key
                self.builds += 1
            return state.tick, self._json
