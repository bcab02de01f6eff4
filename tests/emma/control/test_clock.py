"""The controller's clocks: fake (tests) and real."""

from __future__ import annotations

import pytest

from emma import ConfigurationError
from emma.control.clock import FakeClock, RealClock


def test_fake_clock_moves_only_when_told() -> None:
    clock = FakeClock(10.0)
    assert clock.now() == 10.0
    assert clock.advance(0.5) == 10.5
    clock.sleep_until(12.0)
    assert clock.now() == 12.0
    clock.sleep_until(11.0)  # in the past: returns at once
    assert clock.now() == 12.0
    with pytest.raises(ConfigurationError):
        clock.advance(-1.0)


def test_real_clock_is_monotonic_and_sleeps_until_a_moment() -> None:
    clock = RealClock()
    start = clock.now()
    clock.sleep_until(start + 0.01)
    assert clock.now() >= start + 0.01
