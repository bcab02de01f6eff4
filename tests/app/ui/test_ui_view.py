import numpy as np
import pytest
from _views import make_view

from app.ui._view import (
    format_length,
    format_point,
    is_warning_limit,
    job_view,
    panel_jobs,
)


def _view(**changes):
    return make_view(**{"mode": "robotic", **changes})


def test_arm_is_stopped_by_estop_stop_reasons_or_fault():
    assert _view().arm_status == "ok"
    assert _view(estopped=True).arm_status == "stopped"
    assert _view(stopped_by=("operator lost",)).arm_status == "stopped"
    assert _view(fault="following error").arm_status == "stopped"


def test_tcp_speed_cap_is_not_a_warning_but_joint_limits_are():
    assert not is_warning_limit("path slowed by TCP speed limit")
    assert _view(limits=("path slowed by TCP speed limit",)).arm_status == "ok"
    limited = _view(limits=("path slowed by joint velocity and acceleration limits",))
    assert limited.arm_status == "limited"


def test_the_arm_turns_amber_near_the_tank_or_its_contents():
    assert _view(tank_clearance_ft=1.5).arm_status == "ok"
    assert _view(tank_clearance_ft=0.9).arm_status == "limited"  # amber
    assert _view(tank_clearance_ft=0.9, estopped=True).arm_status == "stopped"


def test_job_progress_is_the_share_of_nodes_reached():
    job = job_view(
        "abc",
        "t1",
        "running",
        {"phase": "solve", "pass_number": 3, "nodes_reached": 30, "nodes_total": 120},
    )
    assert job.fraction == pytest.approx(0.25)
    assert job.text == "running, solve (pass 3), 30 of 120 nodes reached"
    assert job_view("abc", "t1", "queued", None).fraction == 0.0


def test_read_outs_in_feet_and_inches():
    assert format_point(np.array([1.0, -2.0, 3.456])) == "(1.00, -2.00, 3.46) ft"
    assert format_point(None) == "–"
    assert format_length(0.5) == "0.500 ft (6.00 in)"
    assert format_length(None) == "–"


def test_a_job_whose_cancel_was_asked_reads_cancelling_until_it_ends():
    running = job_view("a", "t1", "running", None, cancel_requested=True)
    assert running.text == "cancelling" and not running.cancellable and running.active
    assert job_view("a", "t1", "queued", None).cancellable
    failed = job_view("a", "t1", "failed", None, error="worker died")
    assert failed.text == "failed (worker died)" and not failed.cancellable


def test_the_panel_lists_active_jobs_then_the_newest_finished_ones():
    finished = [job_view(str(i), f"f{i}", "succeeded", None) for i in range(5)]
    active = job_view("r", "r", "running", None)
    listed = panel_jobs([finished[0], active, *finished[1:]])
    assert [job.id for job in listed] == ["r", "0", "1", "2"]
