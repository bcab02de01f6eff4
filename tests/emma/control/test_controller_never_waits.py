"""The e-stop and the tick never wait: planning off the lock, stale plans dropped, the link
watchdog and tick health, all on a FakeClock (threads only where the case needs two)."""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np
import pytest
from _controller_tables import coarse_ik

from emma import default_model
from emma.control.clock import FakeClock
from emma.control.controller import Controller, ControllerSettings, ModeError, StalePlanError
from emma.motion.follower import PathFollower

MODEL = default_model()


# How long a check waits for the planning thread: an upper bound, never a measurement.
# Before it plans, `set_target` solves the target's IK, which on a cold numba cache (a
# fresh clone) compiles the kernels first, for tens of seconds on a loaded machine.
PLAN_WAIT_S = 300.0


class SlowPlanner:
    """`PathFollower.plan` that waits, inside the plan, until the test lets it finish."""

    def __init__(self) -> None:
        self.entered = threading.Event()
        self.release = threading.Event()

    def __call__(self, *args: Any, **kwargs: Any) -> PathFollower:
        self.entered.set()
        assert self.release.wait(10.0), "the test never released the planner"
        return PathFollower.plan(*args, **kwargs)


def robotic_with(planner: SlowPlanner, **settings: Any) -> Controller:
    c = Controller(
        MODEL,
        coarse_ik(),
        clock=FakeClock(),
        planner=planner,
        settings=ControllerSettings(**settings),
    )
    c.set_mode("robotic")
    c.run_ticks(2)
    return c


def target_near(c: Controller, dx_ft: float = 1.5) -> np.ndarray:
    tcp = c.state.tcp_commanded_ft
    return np.array([tcp[0] + dx_ft, tcp[1], tcp[2]])


def plan_in_thread(c: Controller, target: np.ndarray) -> tuple[threading.Thread, list[Any]]:
    outcome: list[Any] = []

    def plan() -> None:
        try:
            outcome.append(c.set_target(target))
        except Exception as error:
            outcome.append(error)

    thread = threading.Thread(target=plan)
    thread.start()
    return thread, outcome


def test_ticks_go_on_while_a_target_is_planned() -> None:
    planner = SlowPlanner()
    c = robotic_with(planner)
    thread, outcome = plan_in_thread(c, target_near(c))
    assert planner.entered.wait(PLAN_WAIT_S)
    before = c.state.tick
    c.run_ticks(25)  # the planner holds no lock the tick needs
    assert c.state.tick == before + 25
    planner.release.set()
    thread.join(PLAN_WAIT_S)
    assert isinstance(outcome[0], int)  # installed: the tick it took effect after
    assert c.run_ticks(5).path_ft is not None


def test_an_estop_while_a_plan_is_computed_acts_on_the_next_tick_and_drops_the_plan() -> None:
    planner = SlowPlanner()
    c = robotic_with(planner)
    thread, outcome = plan_in_thread(c, target_near(c))
    assert planner.entered.wait(PLAN_WAIT_S)
    c.estop("test")  # takes no lock: returns while the plan is still being computed
    state = c.run_ticks(1)
    assert state.estopped and state.mode == "stopped"
    assert any("e-stop (test)" in reason for reason in state.stop_reasons)
    planner.release.set()
    thread.join(PLAN_WAIT_S)
    assert isinstance(outcome[0], StalePlanError)
    assert "dropped" in str(outcome[0])
    held = [c.run_ticks(1) for _ in range(50)]
    assert all(s.path_ft is None and s.target_ft is None for s in held)
    assert not held[-1].dq_commanded.any()


def test_a_newer_target_or_a_mode_change_makes_a_plan_in_progress_stale() -> None:
    planner = SlowPlanner()
    c = robotic_with(planner)
    thread, outcome = plan_in_thread(c, target_near(c))
    assert planner.entered.wait(PLAN_WAIT_S)
    c.set_mode("teleop")
    planner.release.set()
    thread.join(PLAN_WAIT_S)
    assert isinstance(outcome[0], StalePlanError)
    assert c.run_ticks(1).mode == "teleop"


def test_estop_takes_no_lock() -> None:
    c = Controller(MODEL, None, clock=FakeClock())
    with c._lock:  # anything at all holding the controller's lock
        done = threading.Event()
        threading.Thread(target=lambda: (c.estop("lock held"), done.set())).start()
        assert done.wait(5.0)
    assert c.run_ticks(1).estopped


def test_a_pending_estop_refuses_motion_before_its_tick() -> None:
    c = Controller(MODEL, None, clock=FakeClock())
    c.estop("pending")
    with pytest.raises(ModeError, match="e-stop"):
        c.set_mode("teleop")
    with pytest.raises(ModeError, match="being latched"):
        c.reset()


def teleop_moving(**settings: Any) -> tuple[Controller, FakeClock]:
    clock = FakeClock()
    c = Controller(MODEL, None, clock=clock, settings=ControllerSettings(**settings))
    c.set_mode("teleop")
    targets = c.state.q11_commanded.copy()
    targets[0] += math.radians(60.0)
    c.set_joint_targets(targets)
    return c, clock


def test_a_silent_link_stops_a_moving_arm_after_link_timeout() -> None:
    c, _ = teleop_moving(link_timeout_s=0.49, operator_timeout_s=10.0)
    for _ in range(20):
        state = c.run_ticks(1)
        c.link_heartbeat()  # alive, right after each tick
    assert state.mode == "teleop" and state.dq_commanded.any()
    silent = [c.run_ticks(1) for _ in range(80)]  # no heartbeat from here on
    stopped_at = next(i for i, s in enumerate(silent) if s.mode == "stopped")
    # The first tick silent for more than 0.49 s is the 25th (0.50 s).
    assert stopped_at == 24
    assert "link lost: the station was silent for 0.50 s" in silent[stopped_at].stop_reasons
    assert not silent[-1].dq_commanded.any()


def test_a_link_known_lost_stops_on_the_next_tick_and_frees_control() -> None:
    c, _ = teleop_moving(link_timeout_s=0.5)
    c.claim_operator("browser-1")
    c.set_mode("teleop", client_id="browser-1")
    c.run_ticks(10)
    c.link_lost("link lost: the station's process is gone")
    state = c.run_ticks(1)
    assert state.mode == "stopped" and state.operator is None
    assert "link lost: the station's process is gone" in state.stop_reasons


def test_a_silent_link_at_rest_in_stopped_mode_changes_nothing() -> None:
    c = Controller(MODEL, None, clock=FakeClock(), settings=ControllerSettings(link_timeout_s=0.5))
    states = [c.run_ticks(1) for _ in range(100)]
    assert all(s.mode == "stopped" and not s.stop_reasons for s in states)


def test_tick_health_counts_late_and_missed_ticks() -> None:
    clock = FakeClock()
    c = Controller(MODEL, None, clock=clock)
    c.run_ticks(10)
    state = c.state
    assert state.tick_period_s == pytest.approx(0.02)
    assert state.late_ticks == 0 and state.missed_ticks == 0
    clock.advance(0.035)  # this tick comes 35 ms after the previous one: late
    late = c.step()
    assert late.tick_period_s == pytest.approx(0.035)
    assert late.late_ticks == 1 and late.missed_ticks == 1
    assert late.worst_period_s == pytest.approx(0.035)
    clock.advance(0.1)  # 100 ms after the previous: 4 more slots skipped
    assert c.step().missed_ticks == 5
    assert c.run_ticks(3).late_ticks == 2
    assert c.state.worst_tick_s >= c.state.tick_duration_s > 0


def test_the_state_keeps_when_the_latched_estop_arrived() -> None:
    clock = FakeClock(100.0)
    c = Controller(MODEL, None, clock=clock)
    c.run_ticks(3)
    c.estop("first", received_s=100.051)
    c.estop("second", received_s=100.052)  # the first request is the one latched
    state = c.run_ticks(1)
    assert state.estop_received_s == 100.051
    assert "e-stop (first)" in state.stop_reasons
    c.reset()
    assert c.run_ticks(1).estop_received_s is None
