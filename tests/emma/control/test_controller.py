"""The controller: teleop, mode switches, stops and the operator rule, under a FakeClock."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from emma import NonFiniteError, default_model
from emma.control.clock import FakeClock
from emma.control.controller import (
    CommandError,
    ControlHeldError,
    Controller,
    ControllerState,
    ModeError,
)
from emma.drive.plant import SimulatedPlant

MODEL = default_model()
V20 = np.asarray(MODEL.velocity_limits)
A20 = np.asarray(MODEL.acceleration_limits)


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def controller(clock: FakeClock) -> Controller:
    return Controller(MODEL, None, clock=clock)


def run(c: Controller, n: int) -> list[ControllerState]:
    return [c.run_ticks(1) for _ in range(n)]


def assert_smooth(states: list[ControllerState], dt: float, field: str = "q_commanded") -> None:
    """Velocities and accelerations of a run of states within the limits (fp tolerance)."""
    q = np.array([getattr(s, field) for s in states])
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    assert np.all(np.abs(v) <= V20 * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(a) <= A20 * (1 + 1e-6) + 1e-9)


def far_targets(c: Controller) -> np.ndarray:
    targets = c.state.q11_commanded.copy()
    targets[0] = math.radians(60.0)
    targets[1] = math.radians(30.0)
    targets[8] = math.radians(-120.0)
    return targets


def test_when_teleop_target_is_set_expect_the_arm_to_slew_there_within_limits(
    controller: Controller,
) -> None:
    controller.set_mode("teleop")
    targets = far_targets(controller)
    controller.set_joint_targets(targets)
    states = [controller.state, *run(controller, 500)]
    assert_smooth(states, controller.dt)
    assert_smooth(states, controller.dt, "q_measured")
    np.testing.assert_allclose(states[-1].q11_commanded, targets, atol=1e-12)
    np.testing.assert_allclose(states[-1].q_measured, states[-1].q_commanded, atol=1e-9)
    assert states[-1].stop_reasons == ()


def test_joint_targets_by_name_change_only_those_joints(controller: Controller) -> None:
    controller.set_mode("teleop")
    before = controller.state.joint_targets.copy()
    controller.set_joint_targets({"stage2_pitch": 0.5})
    after = controller.run_ticks(1).joint_targets
    assert after[2] == 0.5
    np.testing.assert_array_equal(np.delete(after, 2), np.delete(before, 2))


def test_when_teleop_targets_are_outside_the_limits_expect_them_clamped(
    controller: Controller,
) -> None:
    controller.set_mode("teleop")
    targets = controller.state.q11_commanded.copy()
    targets[1] = math.radians(80.0)
    controller.set_joint_targets(targets)
    assert controller.run_ticks(1).joint_targets[1] == pytest.approx(math.radians(45.0))


def test_when_joint_targets_hold_nan_expect_rejection_and_no_motion(
    controller: Controller,
) -> None:
    controller.set_mode("teleop")
    start = controller.run_ticks(5).q_commanded.copy()
    with pytest.raises(NonFiniteError):
        controller.set_joint_targets(np.full(11, np.nan))
    with pytest.raises(NonFiniteError):
        controller.jog({"mast_roll": math.inf})
    states = run(controller, 50)
    for state in states:
        np.testing.assert_array_equal(state.q_commanded, start)
    assert "NaN" in (states[-1].rejected or "")


def test_commands_with_bad_values_are_refused(controller: Controller) -> None:
    with pytest.raises(CommandError):
        controller.set_mode("fast")
    with pytest.raises(CommandError):
        controller.set_speed_scale(0.0)
    with pytest.raises(ModeError):
        controller.set_joint_targets(np.zeros(11))  # not in teleop
    controller.set_mode("teleop")
    with pytest.raises(ValueError, match="11 values"):
        controller.set_joint_targets(np.zeros(5))
    with pytest.raises(CommandError, match="unknown joint"):
        controller.set_joint_targets({"elbow": 0.1})


def test_when_mode_switches_while_moving_expect_no_jump_and_a_smooth_stop(
    controller: Controller,
) -> None:
    controller.set_mode("teleop")
    controller.set_joint_targets(far_targets(controller))
    states = run(controller, 100)
    moving = states[-1].dq_commanded.copy()
    assert np.abs(moving).max() > 0.5 * V20.max() * 0.1
    controller.set_mode("robotic")  # no target: it holds, slowing from where it is
    states += run(controller, 60)
    controller.set_mode("teleop")
    controller.set_joint_targets(far_targets(controller))
    states += run(controller, 40)
    controller.set_mode("stopped")
    states += run(controller, 80)
    assert_smooth(states, controller.dt)
    assert_smooth(states, controller.dt, "q_measured")
    # The first tick after the switch continues the motion: same direction, no reversal.
    assert states[100].dq_commanded @ moving > 0
    assert states[-1].at_rest or not states[-1].dq_commanded.any()


def test_when_entering_teleop_while_moving_expect_targets_at_the_stopping_point(
    controller: Controller,
) -> None:
    controller.set_mode("teleop")
    controller.set_joint_targets(far_targets(controller))
    run(controller, 100)
    controller.set_mode("stopped")
    controller.set_mode("teleop")
    states = run(controller, 100)
    q = np.array([s.q11_commanded for s in states])
    step = np.diff(q, axis=0)
    # Straight to rest: no joint reverses on the way.
    assert np.all(step * step[0] >= -1e-15)
    np.testing.assert_allclose(states[-1].q11_commanded, states[0].joint_targets, atol=1e-12)


def test_when_estop_while_moving_expect_a_stop_at_the_computed_point_and_a_latch(
    controller: Controller,
) -> None:
    controller.set_mode("teleop")
    controller.set_joint_targets(far_targets(controller))
    states = run(controller, 120)
    limiter = controller._limiter
    q11, dq11 = states[-1].q11_commanded, controller._dq11
    expected = limiter.stop_point(q11, limiter.brake(dq11))
    stop_time = float(limiter.stop_time(dq11))
    controller.estop("test")
    states += run(controller, 100)
    assert_smooth(states, controller.dt)
    after = states[120:]
    stopped_at = next(i for i, s in enumerate(after) if not s.dq_commanded.any())
    assert stopped_at * controller.dt <= stop_time + 1e-9
    np.testing.assert_allclose(after[-1].q11_commanded, expected, atol=1e-12)
    assert after[-1].estopped and after[-1].mode == "stopped"
    assert any("e-stop" in r for r in after[-1].stop_reasons)
    # Latched: no mode may start motion until reset; reset does not restart motion.
    with pytest.raises(ModeError):
        controller.set_mode("teleop")
    controller.reset()
    held = run(controller, 50)
    assert not held[-1].estopped and held[-1].mode == "stopped"
    np.testing.assert_array_equal(held[-1].q_commanded, after[-1].q_commanded)
    controller.set_mode("teleop")  # targets re-seeded where the arm is: still no motion
    for state in run(controller, 50):
        np.testing.assert_array_equal(state.q_commanded, after[-1].q_commanded)


def test_when_reset_while_still_stopping_expect_refusal(controller: Controller) -> None:
    controller.set_mode("teleop")
    controller.set_joint_targets(far_targets(controller))
    run(controller, 100)
    controller.estop()
    run(controller, 2)
    with pytest.raises(ModeError, match="still stopping"):
        controller.reset()


def test_when_jog_stream_goes_stale_expect_decelerate_and_hold(controller: Controller) -> None:
    controller.set_mode("teleop")
    jog = np.zeros(11)
    jog[0] = 0.1
    states = []
    for _ in range(25):  # a live stream: an update every tick for half a second
        controller.jog(jog)
        states += run(controller, 1)
    assert states[-1].dq_commanded[0] == pytest.approx(0.1)
    states += run(controller, 100)  # the stream stops
    assert_smooth(states, controller.dt)
    stale = states[25:]
    # Still moving for the 0.25 s of grace, then a stop at the acceleration limit.
    assert stale[10].dq_commanded[0] == pytest.approx(0.1)
    assert not stale[-1].dq_commanded.any()
    assert any("jog stream stale" in r for r in stale[-1].stop_reasons)
    rest = stale[-1].q_commanded.copy()
    for state in run(controller, 50):
        np.testing.assert_array_equal(state.q_commanded, rest)
    controller.jog(jog)  # a fresh update moves again
    assert controller.run_ticks(2).dq_commanded[0] > 0


def test_when_a_slider_target_persists_without_updates_expect_the_arm_to_get_there(
    controller: Controller,
) -> None:
    controller.set_mode("teleop")
    targets = far_targets(controller)
    controller.set_joint_targets(targets)
    states = run(controller, 1000)  # 20 s, no further command
    assert all(s.stop_reasons == () for s in states)
    np.testing.assert_allclose(states[-1].q11_commanded, targets, atol=1e-12)


def test_when_the_operator_goes_silent_expect_a_controlled_stop(controller: Controller) -> None:
    assert controller.claim_operator("browser-1")
    controller.set_mode("teleop", client_id="browser-1")
    controller.set_joint_targets(far_targets(controller), client_id="browser-1")
    states = []
    for _ in range(10):  # heartbeats every 0.2 s keep it going
        controller.operator_heartbeat("browser-1")
        states += run(controller, 10)
    assert states[-1].mode == "teleop" and np.abs(states[-1].dq_commanded).max() > 0
    states += run(controller, 150)  # silence
    assert_smooth(states, controller.dt)
    last = states[-1]
    assert last.mode == "stopped" and not last.dq_commanded.any()
    assert any("operator lost: browser-1" in r for r in last.stop_reasons)
    assert last.operator is None
    silent_for = next(i for i, s in enumerate(states[100:]) if s.mode == "stopped")
    assert silent_for * controller.dt == pytest.approx(1.0, abs=0.25)


def test_when_the_operator_disconnects_expect_a_controlled_stop(controller: Controller) -> None:
    assert controller.claim_operator("browser-1")
    controller.set_mode("teleop", client_id="browser-1")
    controller.set_joint_targets(far_targets(controller), client_id="browser-1")
    run(controller, 50)
    controller.operator_disconnected("browser-1")
    states = run(controller, 100)
    assert states[0].mode == "stopped"
    assert not states[-1].dq_commanded.any()
    assert any("disconnected" in r for r in states[-1].stop_reasons)


def test_one_operator_at_a_time_and_rest_commands_get_refused_while_one_holds(
    controller: Controller,
) -> None:
    assert controller.claim_operator("browser-1")
    assert not controller.claim_operator("browser-2")
    assert controller.claim_operator("browser-1")  # the holder may claim again
    with pytest.raises(ControlHeldError):
        controller.set_mode("teleop")  # REST
    with pytest.raises(ControlHeldError):
        controller.set_mode("teleop", client_id="browser-2")
    controller.estop("REST")  # from anyone, always
    assert controller.run_ticks(1).estopped
    controller.release_operator("browser-2")  # not the holder: ignored
    assert controller.operator == "browser-1"
    controller.release_operator("browser-1")
    assert controller.operator is None
    controller.reset()  # REST works again
    controller.set_mode("teleop")


def test_when_a_servo_jams_expect_a_following_error_fault_and_reset_at_measured(
    clock: FakeClock,
) -> None:
    plant = SimulatedPlant(np.zeros(20))
    c = Controller(MODEL, None, clock=clock, plant=plant)
    c.set_mode("teleop")
    c.set_joint_targets(far_targets(c))
    run(c, 20)
    plant.stall("mast_roll")
    states = run(c, 200)
    faulted = next(s for s in states if s.fault)
    assert "following error: mast_roll" in faulted.fault
    assert faulted.mode == "stopped"
    assert not states[-1].dq_commanded.any()
    with pytest.raises(ModeError):
        c.set_mode("teleop")
    plant.release()
    c.reset()
    after = c.run_ticks(1)
    assert after.fault is None
    np.testing.assert_allclose(after.q_commanded[0], after.q_measured[0], atol=1e-12)


def test_speed_scale_slows_teleop(clock: FakeClock) -> None:
    c = Controller(MODEL, None, clock=clock)
    c.set_mode("teleop")
    c.set_speed_scale(0.25)
    targets = far_targets(c)
    c.set_joint_targets(targets)
    states = run(c, 400)
    assert states[-1].speed_scale == 0.25
    speeds = np.array([np.max(np.abs(s.dq_commanded) / V20) for s in states])
    assert speeds.max() == pytest.approx(0.25, rel=1e-9)


def test_subscribers_get_states_without_holding_up_the_loop(controller: Controller) -> None:
    seen: list[int] = []
    release = threading.Event()
    got = threading.Event()

    def slow(state: ControllerState) -> None:
        seen.append(state.tick)
        got.set()
        release.wait(5.0)

    unsubscribe = controller.subscribe(slow)
    assert got.wait(5.0)
    run(controller, 100)  # the callback is blocked: the loop goes on
    assert controller.state.tick == 100
    release.set()
    unsubscribe()
    assert seen[0] == 0 and len(seen) < 100


def test_the_loop_thread_runs_and_stops() -> None:
    c = Controller(MODEL, None, rate_hz=200.0)
    c.start()
    try:
        ticks = threading.Event()
        unsubscribe = c.subscribe(lambda s: ticks.set() if s.tick > 3 else None)
        assert ticks.wait(5.0)
        unsubscribe()
    finally:
        c.stop()
    assert not c.running
    frozen = c.state.tick
    assert c.state.tick == frozen
