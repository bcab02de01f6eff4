"""Tick health: how regularly the controller's loop ticks, and how long each tick computes.

Each tick gives `TickHealth.period(now, tick)` its start time: the period since the tick
before is counted late when above `late_tick_s` (logged at most once a second) and as
missed ticks when it spans more than one tick (they are skipped, never caught up in a
burst). `record` keeps the last `TIMING_TICKS` ticks' periods and computing times for
`timing`; `worst_tick_s` and `worst_period_s` are since start.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from typing import NamedTuple

import numpy as np

log = logging.getLogger("emma.control.controller")  # the controller's log, as before

TIMING_TICKS = 3000
"""How many recent ticks `Controller.timing` remembers (one minute at 50 Hz)."""


class TickTiming(NamedTuple):
    """Recent ticks: their numbers `(n,)`, periods since the tick before `(n,)` s and
    computing times `(n,)` s, oldest first."""

    ticks: np.ndarray
    periods_s: np.ndarray
    durations_s: np.ndarray


class TickHealth:
    """Counts of late and missed ticks, the worst period and computing time, recent ticks.

    dt: the tick period (s). late_tick_s: a period above it is a late tick.
    """

    def __init__(self, dt: float, late_tick_s: float) -> None:
        self.dt = dt
        self.late_tick_s = late_tick_s
        self.late_ticks = 0
        self.missed_ticks = 0
        self.worst_tick_s = 0.0
        self.worst_period_s = 0.0
        self._previous_start: float | None = None
        self._last_late_log = -math.inf
        self._recent: deque[tuple[int, float, float]] = deque(maxlen=TIMING_TICKS)

    def period(self, now: float, tick: int) -> float:
        """The period since the previous tick's start (dt for the first tick); counts late
        and missed ticks."""
        previous, self._previous_start = self._previous_start, now
        if previous is None:
            return self.dt
        period = now - previous
        self.worst_period_s = max(self.worst_period_s, period)
        self.missed_ticks += max(0, round(period / self.dt) - 1)
        if period > self.late_tick_s:
            self.late_ticks += 1
            if now - self._last_late_log >= 1.0:  # counted every time, logged once a second
                self._last_late_log = now
                log.warning(
                    "late controller tick %d: %.1f ms since the previous one (late above "
                    "%.0f ms; %d late so far)",
                    tick,
                    period * 1e3,
                    self.late_tick_s * 1e3,
                    self.late_ticks,
                )
        return period

    def computed(self, duration_s: float) -> None:
        """A tick's computing time, for the worst so far."""
        self.worst_tick_s = max(self.worst_tick_s, duration_s)

    def record(self, tick: int, period_s: float, duration_s: float) -> None:
        """Keep a tick's period and computing time among the recent ones."""
        self._recent.append((tick, period_s, duration_s))

    def timing(self, since_tick: int = 0) -> TickTiming:
        """The last `TIMING_TICKS` ticks after `since_tick`: periods and computing times."""
        rows = [row for row in list(self._recent) if row[0] > since_tick]
        values = np.array(rows, dtype=float).reshape(-1, 3)
        return TickTiming(values[:, 0].astype(np.int64), values[:, 1], values[:, 2])
