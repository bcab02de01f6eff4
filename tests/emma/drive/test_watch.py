"""The drive link watched at every tick: each problem named, with its joint and cause."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from emma import default_model
from emma.arm.spec import JOINT_NAMES
from emma.control.state import home_q
from emma.drive.link import FaultCode, Feedback
from emma.drive.watch import LINK_LOST, DriveWatch, WatchSettings, seq_diff

MODEL = default_model()
Q = home_q(MODEL)


def report(q: np.ndarray = Q, *, counter: int = 1, echo: int = 1, **changes: object) -> Feedback:
    base = Feedback(
        q=np.asarray(q, dtype=float),
        dq=np.zeros(20),
        status=np.ones(20, dtype=np.uint16),
        fault=np.zeros(20, dtype=np.uint16),
        counter=counter,
        clock_s=0.0,
        seq_echo=echo,
        gaps=0,
        enabled=True,
        brakes=False,
        stopped_why="",
    )
    return replace(base, **changes)  # type: ignore[arg-type]


def watch_after(seq: int = 1, now: float = 0.0) -> DriveWatch:
    watch = DriveWatch(MODEL, WatchSettings())
    watch.sent(seq, Q, now)
    assert watch.check(report(counter=1, echo=seq), None, now) is None
    return watch


def test_a_fresh_report_that_matches_its_command_is_no_problem() -> None:
    watch = watch_after()
    watch.sent(2, Q, 0.02)
    assert watch.check(report(counter=2, echo=2), None, 0.02) is None
    assert not watch.following_error.any()


def test_a_link_that_says_it_is_down_is_a_lost_link() -> None:
    problem = DriveWatch(MODEL, WatchSettings()).check(None, "connection refused", 0.0)
    assert problem is not None and problem.kind == "link"
    assert problem.text == f"{LINK_LOST}: connection refused"


def test_a_counter_that_stays_put_past_the_timeout_is_a_lost_link() -> None:
    watch = watch_after()
    same = report(counter=1, echo=1)
    assert watch.check(same, None, 0.035) is None  # exactly the timeout: still fresh
    problem = watch.check(same, None, 0.061)
    assert problem is not None and problem.kind == "link"
    assert "counter stayed at 1 for 61 ms (the limit is 35 ms)" in problem.text


def test_no_feedback_at_all_after_the_first_setpoint_is_a_lost_link() -> None:
    watch = DriveWatch(MODEL, WatchSettings())
    watch.sent(1, Q, 0.0)
    assert watch.check(None, None, 0.03) is None
    problem = watch.check(None, None, 0.2)
    assert problem is not None and "no feedback from the drive controller" in problem.text


def test_a_drive_fault_word_names_the_joint_and_the_fault() -> None:
    watch = watch_after()
    fault = np.zeros(20, dtype=np.uint16)
    fault[2] = FaultCode.OVER_TORQUE
    fault[5] = FaultCode.DRIVE
    problem = watch.check(report(counter=2, fault=fault), None, 0.02)
    assert problem is not None and problem.kind == "drive"
    assert problem.text.startswith(f"drive fault on {JOINT_NAMES[2]}: over-torque")
    assert "(and 1 more)" in problem.text


def test_an_unknown_fault_code_says_its_number() -> None:
    watch = watch_after()
    fault = np.zeros(20, dtype=np.uint16)
    fault[0] = 77
    problem = watch.check(report(counter=2, fault=fault), None, 0.02)
    assert problem is not None and "fault code 77 (unknown to the station)" in problem.text


def test_a_drive_controller_that_stopped_by_itself_says_why() -> None:
    watch = watch_after()
    problem = watch.check(report(counter=2, stopped_why="its watchdog"), None, 0.02)
    assert problem is not None
    assert problem.text == "the drive controller stopped the arm by itself: its watchdog"


def test_a_following_error_names_the_joint_against_the_setpoint_acknowledged() -> None:
    watch = watch_after()
    commanded = Q.copy()
    commanded[3] += math.radians(6.0)
    watch.sent(2, commanded, 0.02)
    problem = watch.check(report(Q, counter=2, echo=2), None, 0.02)
    assert problem is not None
    assert problem.text.startswith(f"following error: {JOINT_NAMES[3]} is 6.00 deg")
    assert watch.following_error[3] == pytest.approx(-math.radians(6.0))


def test_a_measured_angle_beyond_its_limit_is_a_fault() -> None:
    watch = watch_after()
    q = Q.copy()
    q[1] = MODEL.upper[1] + math.radians(1.0)
    problem = watch.check(report(q, counter=2), None, 0.02)
    assert problem is not None and problem.text.startswith(f"{JOINT_NAMES[1]} measured at")
    assert "outside its limits" in problem.text


def test_coupled_joints_that_disagree_break_the_coupling() -> None:
    watch = watch_after()
    q = Q.copy()
    q[8] += math.radians(2.0)  # s4c3_pitch, coupled with s4c1_pitch and s4c2_pitch
    problem = watch.check(report(q, counter=2), None, 0.02)
    assert problem is not None
    assert problem.text.startswith("coupling broken: s4c3_pitch measures +2.00 deg from s4c1_pitch")


def test_a_setpoint_acknowledged_that_was_never_sent_is_a_sequence_error() -> None:
    watch = watch_after()
    problem = watch.check(report(counter=2, echo=999), None, 0.02)
    assert problem is not None and "acknowledged setpoint 999" in problem.text


def test_an_acknowledgement_that_goes_back_is_a_sequence_error() -> None:
    watch = watch_after(seq=5)
    for seq in (6, 7):
        watch.sent(seq, Q, 0.02)
    assert watch.check(report(counter=2, echo=7), None, 0.02) is None
    problem = watch.check(report(counter=3, echo=6), None, 0.04)
    assert problem is not None and "went back from 7 to 6" in problem.text


def test_setpoints_the_drive_controller_found_missing_are_a_gap() -> None:
    watch = watch_after()
    watch.sent(2, Q, 0.02)
    problem = watch.check(report(counter=2, echo=2, gaps=3), None, 0.02)
    assert problem is not None and problem.text == (
        "sequence gap: the drive controller found 3 setpoint(s) missing"
    )


def test_after_a_lost_link_the_next_fresh_report_starts_the_counts_again() -> None:
    watch = watch_after(seq=40)
    assert watch.check(None, "gone", 0.05) is not None
    watch.sent(41, Q, 0.06)
    # A restarted drive controller: its counter, sequence and gaps from zero.
    assert watch.check(report(counter=1, echo=0), None, 0.06) is None
    watch.sent(42, Q, 0.08)
    assert watch.check(report(counter=2, echo=42), None, 0.08) is None


def test_the_sequence_wraps_at_two_to_the_32() -> None:
    assert seq_diff(2**32 - 1, 0) == 1
    assert seq_diff(5, 3) == 2**32 - 2
