"""The simulated plant (first-order lag, stall) and the clocks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emma import ConfigurationError
from emma.control.clock import FakeClock, RealClock
from emma.drive.plant import SimulatedPlant


def test_plant_follows_a_step_as_a_first_order_lag() -> None:
    plant = SimulatedPlant(np.zeros(20), lag_s=0.05)
    command = np.full(20, 0.1)
    measured = [plant.update(command, 0.02)[0] for _ in range(10)]
    expected = [0.1 * (1.0 - math.exp(-0.02 * (k + 1) / 0.05)) for k in range(10)]
    np.testing.assert_allclose(measured, expected, rtol=1e-12)


def test_plant_with_no_lag_is_where_it_is_told() -> None:
    plant = SimulatedPlant(np.zeros(20), lag_s=0.0)
    np.testing.assert_array_equal(plant.update(np.full(20, 0.3), 0.02), np.full(20, 0.3))


def test_a_stalled_joint_stays_and_the_others_follow() -> None:
    plant = SimulatedPlant(np.zeros(20))
    plant.stall("stage1_pitch")
    measured = plant.update(np.full(20, 0.2), 0.02)
    assert measured[1] == 0.0 and measured[2] > 0.0
    plant.release()
    assert plant.update(np.full(20, 0.2), 0.02)[1] > 0.0


def test_plant_rejects_a_negative_lag() -> None:
    with pytest.raises(ConfigurationError):
        SimulatedPlant(np.zeros(20), lag_s=-1.0)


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
