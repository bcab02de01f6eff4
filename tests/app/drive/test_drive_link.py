"""The controller over a real `emma drive-sim` process on loopback: moves end where they do
on `sim`, every injected fault stops the arm with its name and nothing moves until a reset,
a lost link resynchronises without a jump, and the e-stop holds with the link stalled."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from _drive_sim import DriveSim, drive_sim, wait_for

from app.drive.client import OpcUaDrive
from app.drive.config import drive_config
from app.drive.faults import call, read
from emma import default_model
from emma.control.clock import FakeClock
from emma.control.controller import Controller, ControllerSettings
from emma.control.state import ControllerState
from emma.drive.dynamics import DriveSettings
from emma.drive.watch import LINK_LOST
from emma.errors import DriveLinkError, ModeError

MODEL = default_model()
RESOLUTION = DriveSettings().resolution_rad
SETTINGS = ControllerSettings(feedback_timeout_s=0.3)
# The simulator's own watchdog generous: the controller here ticks in the test's process,
# at the normal priority, and on a loaded machine (CI) went 100 ms, then 300 ms, without a
# setpoint, so the drives stopped the arm before the fault a test injected. The stalls
# below outlast it (the watchdog itself: tests/emma/drive/test_dynamics.py).
WATCHDOG_MS = 1000
WATCHDOG = ("--watchdog-ms", str(WATCHDOG_MS))


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DriveSim]:
    with drive_sim(tmp_path_factory.mktemp("drive-sim"), *WATCHDOG) as running:
        yield running


def over_link(url: str) -> Controller:
    """A controller over the drive controller at `url`, ticking, drives enabled."""
    drive = OpcUaDrive(drive_config(url))
    first = drive.wait_connected(10.0)
    assert first is not None, drive.link()
    # A generous feedback timeout: the simulator shares a loaded machine with the suite
    # (the 35 ms default's figures are bench/drive.py's).
    controller = Controller(MODEL, None, drive=drive, initial_q=first.q, settings=SETTINGS)
    controller.start()
    wait_for(lambda: controller.state.drive is not None, "the drives' first report")
    if controller.state.fault is None:
        wait_for(lambda: enabled(controller.state) or controller.state.fault, "drives enabled")
    if controller.state.fault is not None:  # a fault left by a test before: cleared
        wait_for(lambda: controller.state.at_rest, "the arm at rest")
        controller.reset()
    wait_for(lambda: enabled(controller.state), "the drives enabled", said=lambda: said(controller))
    return controller


def said(controller: Controller) -> str:
    state = controller.state
    return f"mode {state.mode}, fault {state.fault!r}, drive {state.drive!r}"


def enabled(state: ControllerState) -> bool:
    return state.drive is not None and state.drive.enabled


@pytest.fixture
def arm(sim: DriveSim) -> Iterator[Controller]:
    call(sim.url, "Release")
    controller = over_link(sim.url)
    yield controller
    controller.close()
    call(sim.url, "Release")


def move_teleop(controller: Controller, joint: int, by_deg: float) -> np.ndarray:
    controller.set_mode("teleop")
    targets = np.array(controller.state.q11_commanded)
    targets[joint] += math.radians(by_deg)
    controller.set_joint_targets(targets)
    return targets


def settled(controller: Controller) -> ControllerState:
    wait_for(lambda: controller.state.at_rest, "the arm at rest", timeout_s=30.0)
    return controller.state


def faulted_with(controller: Controller, *words: str) -> ControllerState:
    wait_for(lambda: controller.state.fault is not None, "a latched fault")
    state = controller.state
    assert state.mode == "stopped", state.mode
    for word in words:
        assert word in state.fault, state.fault  # type: ignore[operator]
    return state


def test_a_teleop_move_ends_as_it_does_on_the_simulated_plant(arm: Controller) -> None:
    fake = Controller(MODEL, None, clock=FakeClock(0.0), initial_q=arm.state.q_measured)
    move_teleop(fake, 2, 4.0)
    fake.run_ticks(400)
    targets = move_teleop(arm, 2, 4.0)
    wait_for(lambda: abs(arm.state.q11_commanded[2] - targets[2]) < 1e-9, "the target reached")
    state = settled(arm)
    np.testing.assert_allclose(state.q_measured, fake.state.q_measured, atol=RESOLUTION)
    assert state.q11_commanded[2] == pytest.approx(targets[2])
    assert state.drive is not None and state.drive.kind == "opcua"
    assert state.drive.round_trip_s is not None and state.drive.round_trip_s < 1.0
    assert state.fault is None


def test_a_drive_fault_stops_the_arm_named_and_nothing_moves_until_a_reset(
    arm: Controller, sim: DriveSim
) -> None:
    move_teleop(arm, 1, 20.0)
    wait_for(lambda: not arm.state.at_rest, "the arm moving")
    call(sim.url, "InjectDriveFault", "stage3_pitch", 1)
    faulted_with(arm, "drive fault on stage3_pitch", "internal fault")
    still = settled(arm).q_measured.copy()
    with pytest.raises(ModeError, match="reset first"):
        arm.set_mode("teleop")
    assert arm.state.drive is not None and not arm.state.drive.enabled
    np.testing.assert_allclose(arm.state.q_measured, still, atol=RESOLUTION)
    call(sim.url, "Release")
    arm.reset()
    wait_for(lambda: enabled(arm.state), "the drives enabled again")
    np.testing.assert_allclose(arm.state.q_commanded, still, atol=RESOLUTION)


def test_a_frozen_encoder_is_a_following_error(arm: Controller, sim: DriveSim) -> None:
    call(sim.url, "FreezeEncoder", "stage2_pitch")
    move_teleop(arm, 2, 30.0)
    faulted_with(arm, "following error: stage2_pitch")


def test_a_jammed_joint_stops_the_arm(arm: Controller, sim: DriveSim) -> None:
    call(sim.url, "Jam", "mast_roll")
    move_teleop(arm, 0, 30.0)
    state = faulted_with(arm, "mast_roll")
    assert "following error" in state.fault or "over-torque" in state.fault  # type: ignore[operator]


def test_a_stalled_link_is_lost_within_the_timeout_and_the_drives_stop_by_themselves(
    arm: Controller, sim: DriveSim
) -> None:
    move_teleop(arm, 1, 25.0)
    wait_for(lambda: not arm.state.at_rest, "the arm moving")
    call(sim.url, "StallLink", WATCHDOG_MS + 1500)
    state = faulted_with(arm, LINK_LOST, "for")
    with pytest.raises(DriveLinkError, match=LINK_LOST):
        arm.set_mode("teleop")
    # Back: the drive controller says its watchdog stopped the arm, and the station
    # resynchronised from the measured angles (no jump to the old command).
    wait_for(lambda: arm.state.drive is not None and arm.state.drive.link is None, "link back")
    wait_for(lambda: arm.state.drive.stopped_why != "", "the drives' own stop")  # type: ignore[union-attr]
    assert "watchdog" in arm.state.drive.stopped_why  # type: ignore[union-attr]
    state = settled(arm)
    np.testing.assert_allclose(state.q_commanded, state.q_measured, atol=math.radians(0.5))
    assert state.fault is not None and state.fault.startswith(LINK_LOST)
    arm.reset()
    wait_for(lambda: enabled(arm.state), "the drives enabled after the reset")
    assert arm.state.fault is None


def test_the_estop_with_the_link_stalled_latches_and_the_drives_stop_themselves(
    arm: Controller, sim: DriveSim
) -> None:
    move_teleop(arm, 1, 25.0)
    wait_for(lambda: not arm.state.at_rest, "the arm moving")
    call(sim.url, "StallLink", WATCHDOG_MS + 1000)
    arm.estop("operator pressed the e-stop")
    wait_for(lambda: arm.state.estopped, "the e-stop latched in the station")
    assert arm.state.mode == "stopped"
    wait_for(lambda: arm.state.drive is not None and arm.state.drive.link is None, "link back")
    wait_for(lambda: "watchdog" in arm.state.drive.stopped_why, "the drives' own stop")  # type: ignore[union-attr]
    settled(arm)
    fb = read(sim.url, "EmmaArm.Feedback.Enabled", "EmmaArm.Feedback.Brakes")
    assert fb == [False, True]


def test_a_killed_simulator_is_a_lost_link_and_its_return_resynchronises(
    tmp_path: Path,
) -> None:
    with drive_sim(tmp_path, *WATCHDOG) as own:
        arm = over_link(own.url)
        try:
            move_teleop(arm, 0, 15.0)
            wait_for(lambda: not arm.state.at_rest, "the arm moving")
            own.kill()
            faulted_with(arm, LINK_LOST)
            with pytest.raises(DriveLinkError):
                arm.reset()  # not while the link is down
            own.start()  # the arm stayed where it was (its state file)
            wait_for(lambda: arm.state.drive.link is None, "link back")  # type: ignore[union-attr]
            state = settled(arm)
            np.testing.assert_allclose(state.q_commanded, state.q_measured, atol=math.radians(0.5))
            arm.reset()
            wait_for(lambda: enabled(arm.state), "the drives enabled after the reset")
            before = arm.state.q_measured.copy()
            # The old target is gone: nothing moves after the reset.
            wait_for(lambda: arm.state.at_rest, "the arm at rest")
            np.testing.assert_allclose(arm.state.q_measured, before, atol=RESOLUTION)
            assert arm.state.mode == "stopped"
        finally:
            arm.close()


def test_a_restarted_simulator_is_a_lost_link_and_comes_back_latched(
    tmp_path: Path,
) -> None:
    with drive_sim(tmp_path, *WATCHDOG) as own:
        arm = over_link(own.url)
        try:
            call(own.url, "Restart")
            faulted_with(arm, LINK_LOST)
            wait_for(lambda: arm.state.drive.link is None, "link back")  # type: ignore[union-attr]
            assert arm.state.drive.counter < 1000  # type: ignore[union-attr]
            settled(arm)
            arm.reset()
            wait_for(lambda: enabled(arm.state), "the drives enabled after the reset")
        finally:
            arm.close()
