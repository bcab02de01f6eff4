"""The simulated plant (first-order lag, stall) and the `sim` drive over it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emma import ConfigurationError
from emma.drive.link import Setpoint
from emma.drive.plant import SimulatedPlant
from emma.drive.sim import SimDrive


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


def test_the_sim_drive_acknowledges_each_setpoint_at_once_as_the_plant_moved() -> None:
    plant = SimulatedPlant(np.zeros(20), lag_s=0.05)
    drive = SimDrive(plant)
    drive.reset(np.zeros(20))
    command = np.full(20, 0.1)
    fb = drive.exchange(Setpoint(7, command, np.zeros(20), True, False), 0.02)
    alpha = -math.expm1(-0.02 / 0.05)
    np.testing.assert_allclose(fb.q, alpha * command)
    np.testing.assert_allclose(fb.dq, alpha * command / 0.02)
    assert fb.seq_echo == 7 and fb.counter == 1 and fb.enabled and drive.link() is None
    assert drive.exchange(Setpoint(8, command, np.zeros(20), True, False), 0.02).counter == 2
