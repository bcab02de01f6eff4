"""Robotic mode on the real table IK (a coarse table trained in the session) and paths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _controller_tables import coarse_ik

from emma import default_model
from emma.control.clock import FakeClock
from emma.control.controller import (
    Controller,
    ControllerSettings,
    ControllerState,
    ModeError,
    OutOfWorkspaceError,
)

MODEL = default_model()
INCH = 1.0 / 12.0
V20 = np.asarray(MODEL.velocity_limits)
A20 = np.asarray(MODEL.acceleration_limits)


def robotic(**settings: float) -> Controller:
    c = Controller(MODEL, coarse_ik(), clock=FakeClock(), settings=ControllerSettings(**settings))
    c.set_mode("robotic")
    return c


def run_until_arrived(c: Controller, limit_s: float = 120.0) -> list[ControllerState]:
    states = []
    for _ in range(round(limit_s * c.rate_hz)):
        states.append(c.run_ticks(1))
        if c.state.path_ft is None and not c.state.dq_commanded.any():
            break
    return states


def off_path_ft(path, points: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Distance of each point `(N, 3)` to the path (dense samples of its geometry)."""
    dense = path.point_at(np.linspace(0.0, path.length_ft, 20001))
    return np.array([np.min(np.linalg.norm(dense - p, axis=1)) for p in points])


def assert_smooth(states: list[ControllerState], dt: float, field: str = "q_commanded") -> None:
    q = np.array([getattr(s, field) for s in states])
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    assert np.all(np.abs(v) <= V20 * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(a) <= A20 * (1 + 1e-6) + 1e-9)


def test_when_target_is_reachable_expect_arrival_within_a_hundredth_of_an_inch() -> None:
    c = robotic()
    target = np.array([30.0, 4.0, 9.0])
    c.set_target(target)
    path = c._follower.path  # type: ignore[union-attr]
    assert c.state.path_ft is None  # published on the next tick
    states = run_until_arrived(c)
    assert states[0].path_ft is not None and states[0].target_ft is not None
    final = states[-1]
    assert np.linalg.norm(final.tcp_commanded_ft - target) < 0.01 * INCH
    settled = c.run_for(1.0)
    assert np.linalg.norm(settled.tcp_ft - target) < 0.01 * INCH  # measured, too
    assert final.path_ft is None and final.mode == "robotic"
    assert_smooth(states, c.dt)
    tcp = np.array([s.tcp_commanded_ft for s in states])
    assert off_path_ft(path, tcp[::5]).max() < INCH
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / c.dt
    assert speed.max() <= 0.75 * (1 + 1e-6)


def test_when_joint_limits_bind_expect_slower_progress_and_the_tcp_on_the_path() -> None:
    # A TCP speed the joints cannot give: their limits bind along most of the path.
    c = robotic(tcp_speed_ft_s=4.0, tcp_acceleration_ft_s2=4.0)
    target = np.array([22.0, -6.0, 16.0])
    c.set_target(target)
    path = c._follower.path  # type: ignore[union-attr]
    states = run_until_arrived(c)
    bound = [s for s in states if any("joint velocity and acceleration" in w for w in s.limits)]
    assert len(bound) > len(states) // 3
    assert_smooth(states, c.dt)
    assert_smooth(states, c.dt, "q_measured")
    tcp = np.array([s.tcp_commanded_ft for s in states])
    measured = np.array([s.tcp_ft for s in states])
    assert off_path_ft(path, tcp[::3]).max() < INCH
    assert off_path_ft(path, measured[::3]).max() < INCH
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / c.dt
    assert speed.max() < 4.0  # the joints, not the TCP limit, set the pace
    assert np.linalg.norm(states[-1].tcp_commanded_ft - target) < 0.01 * INCH


def test_when_target_is_out_of_the_workspace_expect_refusal_with_the_nearest_point() -> None:
    c = robotic()
    before = c.run_ticks(3)
    with pytest.raises(OutOfWorkspaceError) as refused:
        c.set_target([10.0, 0.0, 10.0])  # inside the riser's shadow, not in the table
    assert refused.value.reason == "out of workspace"
    nearest = refused.value.nearest_ft
    assert bool(coarse_ik().solve(nearest).ok)
    # Nearer than the table's inner edge (15, 0, 10): the arm reaches in beyond its cells.
    assert np.linalg.norm(nearest - [10.0, 0.0, 10.0]) < 5.0 - 1.0
    states = [c.run_ticks(1) for _ in range(50)]
    for state in states:
        np.testing.assert_array_equal(state.q_commanded, before.q_commanded)
    assert "nearest reachable point" in (states[-1].rejected or "")


def test_when_a_new_target_comes_while_moving_expect_a_replan_without_a_jump() -> None:
    c = robotic()
    c.set_target([32.0, 0.0, 12.0])
    states = [c.run_ticks(1) for _ in range(150)]
    assert np.abs(states[-1].dq_commanded).max() > 0
    second = np.array([24.0, 10.0, 14.0])
    c.set_target(second)
    states += run_until_arrived(c)
    assert_smooth(states, c.dt)
    assert_smooth(states, c.dt, "q_measured")
    assert np.linalg.norm(states[-1].tcp_commanded_ft - second) < 0.01 * INCH


def test_when_the_target_moves_every_tick_expect_smooth_following() -> None:
    c = robotic()
    centre = np.array([28.0, 0.0, 12.0])
    states = []
    for i in range(300):
        angle = 2 * math.pi * i / 300
        c.set_target(centre + 2.0 * np.array([math.cos(angle), 0.0, math.sin(angle)]))
        states.append(c.run_ticks(1))
    assert_smooth(states, c.dt)
    moved = np.linalg.norm(states[-1].tcp_commanded_ft - states[0].tcp_commanded_ft)
    assert moved > 1.0


def test_when_robotic_motion_switches_to_teleop_expect_no_jump() -> None:
    c = robotic()
    c.set_target([32.0, -4.0, 6.0])
    states = [c.run_ticks(1) for _ in range(120)]
    c.set_mode("teleop")
    states += [c.run_ticks(1) for _ in range(100)]
    assert_smooth(states, c.dt)
    assert not states[-1].dq_commanded.any()
    assert states[-1].path_ft is None and states[-1].target_ft is None


def test_robotic_targets_need_robotic_mode() -> None:
    c = Controller(MODEL, coarse_ik(), clock=FakeClock())
    with pytest.raises(ModeError):
        c.set_target([30.0, 0.0, 10.0])


def test_when_the_path_passes_where_the_ik_is_off_expect_refusal_and_no_motion(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import dataclasses

    import emma.motion.paths

    real = emma.motion.paths.plan_path

    def off_by_two_inches(*args: object, **kwargs: object) -> emma.motion.paths.Path:
        return dataclasses.replace(real(*args, **kwargs), max_error_ft=2.0 * INCH)  # type: ignore[arg-type]

    monkeypatch.setattr(emma.motion.paths, "plan_path", off_by_two_inches)
    c = robotic()
    before = c.run_ticks(2)
    with pytest.raises(OutOfWorkspaceError) as refused:
        c.set_target([32.0, 0.0, 12.0])
    assert refused.value.reason == "path error above tolerance"
    assert "2.00 in off" in str(refused.value)
    for state in [c.run_ticks(1) for _ in range(20)]:
        np.testing.assert_array_equal(state.q_commanded, before.q_commanded)
        assert state.path_ft is None and state.target_ft is None


class _JumpingPath:
    """A real planned path whose configurations jump (wrist roll +0.5 deg, stage 2 pitch
    +0.05 deg) half way along: what a table IK does where neighbouring cells take different
    arm shapes."""

    def __init__(self, path) -> None:  # type: ignore[no-untyped-def]
        self._path = path
        self.at = 0.5 * path.length_ft

    def __getattr__(self, name: str) -> object:
        return getattr(self._path, name)

    def q_at(self, s):  # type: ignore[no-untyped-def]
        q = np.array(self._path.q_at(s))
        jump = np.asarray(s) > self.at
        q[..., 16] += np.where(jump, math.radians(0.5), 0.0)
        q[..., 2] += np.where(jump, math.radians(0.05), 0.0)
        return q


def test_when_the_ik_jumps_along_the_path_expect_a_limited_slew_across_and_arrival(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import emma.motion.paths

    real = emma.motion.paths.plan_path
    monkeypatch.setattr(emma.motion.paths, "plan_path", lambda *a, **k: _JumpingPath(real(*a, **k)))
    c = robotic()
    c.set_target([32.0, 0.0, 12.0])
    path = c._follower.path  # type: ignore[union-attr]
    states = run_until_arrived(c)
    assert_smooth(states, c.dt)
    assert_smooth(states, c.dt, "q_measured")
    assert any("rejoining" in w for s in states for w in s.limits)
    tcp = np.array([s.tcp_commanded_ft for s in states])
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / c.dt
    assert speed.max() <= 0.75 * 1.01  # the slew across keeps the TCP speed limit, too
    end = path.q_at(path.length_ft)  # the jumped configuration at the end
    np.testing.assert_allclose(states[-1].q_commanded, end, atol=1e-9)
    assert states[-1].rejected is None


class _MissingPath(_JumpingPath):
    """A real path whose configurations miss it (stage 1 pitch +3 deg, a 1.7 ft miss)
    beyond half way: what a table IK does where its refinement fails."""

    def q_at(self, s):  # type: ignore[no-untyped-def]
        q = np.array(self._path.q_at(s))
        q[..., 1] += np.where(np.asarray(s) > self.at, math.radians(3.0), 0.0)
        return q


def test_when_the_ik_misses_the_path_ahead_expect_a_stop_short_of_it_and_the_reason(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import emma.motion.paths

    real = emma.motion.paths.plan_path
    monkeypatch.setattr(emma.motion.paths, "plan_path", lambda *a, **k: _MissingPath(real(*a, **k)))
    c = robotic()
    c.set_target([32.0, 0.0, 12.0])
    path = c._follower.path  # type: ignore[union-attr]
    states = run_until_arrived(c)
    assert_smooth(states, c.dt)
    assert "table IK misses the path" in (states[-1].rejected or "")
    assert states[-1].path_ft is None and not states[-1].dq_commanded.any()
    tcp = np.array([s.tcp_commanded_ft for s in states])
    assert off_path_ft(path._path, tcp[::3]).max() < INCH  # it never followed the miss
