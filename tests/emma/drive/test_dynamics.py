"""The drive controller that `emma drive-sim` plays: it follows, saturates, quantises, and
stops the arm by itself (watchdog, e-stop, faults), leaving a stop only on a new enable."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emma import ConfigurationError, default_model
from emma.control.state import home_q
from emma.drive.dynamics import DriveController, DriveSettings
from emma.drive.link import FaultCode, Setpoint, Status

MODEL = default_model()
Q = home_q(MODEL)


def setpoint(seq: int, q: np.ndarray = Q, *, enable: bool = True, estop: bool = False) -> Setpoint:
    return Setpoint(seq=seq, q=np.asarray(q, float), dq=np.zeros(20), enable=enable, estop=estop)


def drive_to(drives: DriveController, target: np.ndarray, *, start: int = 1, ticks: int = 100,
             t0: float = 0.0) -> float:  # fmt: skip
    """Enabled where the arm is, then setpoints every 20 ms at `target`; returns the time
    of the last."""
    if not drives.enabled:
        drives.apply(setpoint(start, drives.measured()), t0)
        start, t0 = start + 1, t0 + 0.02
    now = t0
    for k in range(ticks):
        now = t0 + 0.02 * k
        drives.apply(setpoint(start + k, target), now)
    return now


def test_it_starts_disabled_braked_and_enables_on_a_setpoint_where_the_arm_is() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    fb = drives.feedback()
    assert not fb.enabled and fb.brakes
    drives.apply(setpoint(1), 0.0)
    fb = drives.feedback()
    assert fb.enabled and not fb.brakes and fb.seq_echo == 1
    assert np.all(fb.status & Status.ENABLED)


def test_it_follows_a_step_to_within_one_encoder_count() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    target = Q.copy()
    target[0] += math.radians(2.0)
    drive_to(drives, target, ticks=150)
    fb = drives.feedback()
    assert abs(fb.q[0] - target[0]) <= drives.settings.resolution_rad
    assert fb.q[0] == pytest.approx(round(fb.q[0] / drives.settings.resolution_rad)
                                    * drives.settings.resolution_rad)  # fmt: skip


def test_each_joint_saturates_at_its_top_speed() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    target = Q.copy()
    target[0] += math.radians(60.0)
    drive_to(drives, target, ticks=10)
    top = MODEL.velocity_limits[0] * drives.settings.speed_factor
    assert abs(drives.v[0]) == pytest.approx(top)


def test_no_fresh_setpoint_for_the_watchdog_stops_the_arm_by_itself() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    target = Q.copy()
    target[0] += math.radians(30.0)
    last = drive_to(drives, target, ticks=20)
    assert drives.feedback().dq[0] > 0
    drives.tick(last + 0.05)
    assert drives.feedback().enabled  # within the watchdog
    drives.tick(last + 0.12)
    fb = drives.feedback()
    assert not fb.enabled and "watchdog: no fresh setpoint for 100 ms" in fb.stopped_why
    drives.tick(last + 2.0)
    fb = drives.feedback()
    assert fb.brakes and not np.any(fb.dq)
    # Setpoints again, enable still high: it stays stopped until enable rises anew.
    drives.apply(setpoint(100, drives.measured()), last + 2.02)
    assert not drives.feedback().enabled
    drives.apply(setpoint(101, drives.measured(), enable=False), last + 2.04)
    drives.apply(setpoint(102, drives.measured()), last + 2.06)
    fb = drives.feedback()
    assert fb.enabled and fb.stopped_why == ""


def test_the_ramp_down_respects_the_drives_deceleration() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    target = Q.copy()
    target[0] += math.radians(60.0)
    last = drive_to(drives, target, ticks=25)
    speed = abs(drives.v[0])
    drives.apply(setpoint(100, target, estop=True), last + 0.02)
    drives.advance(last + 0.12)
    decel = MODEL.acceleration_limits[0] * drives.settings.deceleration_factor
    assert abs(drives.v[0]) == pytest.approx(max(0.0, speed - decel * 0.1), abs=1e-9)
    assert drives.estop_seen_at == pytest.approx(last + 0.02)
    assert drives.feedback().status[0] & Status.ESTOP


def test_enabling_far_from_the_measured_angle_is_refused_with_a_fault() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    far = Q.copy()
    far[4] += math.radians(5.0)
    drives.apply(setpoint(1, far), 0.0)
    fb = drives.feedback()
    assert not fb.enabled and fb.fault[4] == FaultCode.ENABLE_FAR
    assert fb.fault[0] == 0


def test_a_jammed_joint_faults_over_torque_and_the_arm_stops() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    drives.apply(setpoint(1), 0.0)
    drives.jam("stage2_pitch")
    target = Q.copy()
    target[2] += math.radians(10.0)
    drive_to(drives, target, start=2, ticks=30, t0=0.02)
    fb = drives.feedback()
    assert fb.fault[2] == FaultCode.OVER_TORQUE and not fb.enabled
    assert fb.q[2] == pytest.approx(Q[2], abs=drives.settings.resolution_rad)


def test_a_frozen_encoder_reads_still_while_the_joint_moves() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    drives.apply(setpoint(1), 0.0)
    drives.freeze_encoder(1)
    target = Q.copy()
    target[1] += math.radians(3.0)
    drive_to(drives, target, start=2, ticks=50, t0=0.02)
    fb = drives.feedback()
    assert fb.q[1] == pytest.approx(Q[1], abs=drives.settings.resolution_rad)
    assert drives.q[1] == pytest.approx(target[1], abs=1e-3)  # the joint itself moved
    assert fb.fault[1] == 0  # the drive does not know


def test_an_injected_drive_fault_stays_until_released_and_enabled_again() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    drives.apply(setpoint(1), 0.0)
    drives.drive_fault("wrist_roll")
    drives.advance(0.01)
    fb = drives.feedback()
    assert fb.fault[16] == FaultCode.DRIVE and not fb.enabled
    drives.apply(setpoint(2, enable=False), 0.02)
    drives.apply(setpoint(3), 0.04)
    assert drives.feedback().fault[16] == FaultCode.DRIVE  # still injected
    drives.release()
    drives.apply(setpoint(4, enable=False), 0.06)
    drives.apply(setpoint(5), 0.08)
    fb = drives.feedback()
    assert fb.enabled and not fb.fault.any()


def test_it_counts_setpoints_missing_from_the_sequence() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    for seq in (1, 2, 5, 6):
        drives.apply(setpoint(seq), 0.02 * seq)
    assert drives.feedback().gaps == 2
    drives.apply(setpoint(1), 0.2)  # a new sequence (a station restarted): no gap
    assert drives.feedback().gaps == 2


def test_a_restart_keeps_the_arm_and_starts_its_software_from_zero() -> None:
    drives = DriveController(MODEL, Q, 0.0)
    target = Q.copy()
    target[0] += math.radians(1.0)
    drive_to(drives, target, ticks=60)
    where = drives.q.copy()
    drives.restart(5.0)
    fb = drives.feedback()
    assert fb.counter == 0 and fb.seq_echo == 0 and not fb.enabled and fb.brakes
    np.testing.assert_array_equal(drives.q, where)


def test_bad_settings_and_joints_are_refused_with_what_is_allowed() -> None:
    with pytest.raises(ConfigurationError, match="encoder_counts"):
        DriveSettings(encoder_counts=3)
    with pytest.raises(ConfigurationError, match="finite"):
        DriveSettings(watchdog_s=-1.0)
    drives = DriveController(MODEL, Q, 0.0)
    with pytest.raises(ConfigurationError, match="unknown joint 'elbow'; the joints are"):
        drives.jam("elbow")
    with pytest.raises(ConfigurationError, match="0 to 19"):
        drives.freeze_encoder(20)
