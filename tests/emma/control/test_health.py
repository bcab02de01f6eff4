"""Tick health on its own: periods, late and missed ticks, the worst, the recent ticks."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from emma.control.health import TIMING_TICKS, TickHealth

DT = 0.02


def test_the_first_tick_has_the_nominal_period() -> None:
    health = TickHealth(DT, late_tick_s=0.03)
    assert health.period(100.0, 1) == DT
    assert health.late_ticks == health.missed_ticks == 0 and health.worst_period_s == 0.0


def test_a_late_tick_counts_once_and_its_skipped_slots_as_missed() -> None:
    health = TickHealth(DT, late_tick_s=0.03)
    health.period(0.0, 1)
    assert health.period(0.02, 2) == pytest.approx(0.02)
    assert health.late_ticks == 0 and health.missed_ticks == 0
    assert health.period(0.12, 3) == pytest.approx(0.1)  # 100 ms: 4 slots skipped
    assert health.late_ticks == 1 and health.missed_ticks == 4
    assert health.worst_period_s == pytest.approx(0.1)
    health.period(0.14, 4)
    assert health.worst_period_s == pytest.approx(0.1)  # the worst stays


def test_late_ticks_are_counted_every_time_and_logged_once_a_second(
    caplog: pytest.LogCaptureFixture,
) -> None:
    health = TickHealth(DT, late_tick_s=0.03)
    with caplog.at_level(logging.WARNING, logger="emma.control.controller"):
        now = 0.0
        health.period(now, 1)
        for tick in range(2, 12):  # ten late ticks within half a second
            now += 0.05
            health.period(now, tick)
    assert health.late_ticks == 10
    late = [r for r in caplog.records if "late controller tick" in r.getMessage()]
    assert len(late) == 1 and "late controller tick 2: 50.0 ms" in late[0].getMessage()


def test_recent_ticks_are_kept_oldest_first_and_only_the_last_ones() -> None:
    health = TickHealth(DT, late_tick_s=0.03)
    for tick in range(1, TIMING_TICKS + 11):
        health.record(tick, DT, 0.001 * (tick % 7))
    timing = health.timing()
    assert len(timing.ticks) == TIMING_TICKS and timing.ticks[0] == 11
    assert timing.ticks.dtype == np.int64 and np.all(np.diff(timing.ticks) == 1)
    since = health.timing(since_tick=TIMING_TICKS + 5)
    assert list(since.ticks) == [TIMING_TICKS + k for k in range(6, 11)]
    assert since.durations_s[0] == pytest.approx(0.001 * ((TIMING_TICKS + 6) % 7))
    assert len(TickHealth(DT, 0.03).timing().ticks) == 0


def test_the_worst_computing_time_is_the_largest_seen() -> None:
    health = TickHealth(DT, late_tick_s=0.03)
    for duration in (0.002, 0.009, 0.004):
        health.computed(duration)
    assert health.worst_tick_s == 0.009
