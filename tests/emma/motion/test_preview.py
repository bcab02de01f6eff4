"""The preview of a robotic target against the path the controller then follows: the
same path, its length and distance, the joints' motion, and the duration."""

from __future__ import annotations

import numpy as np
import pytest
from _controller_tables import coarse_ik

from emma import default_model
from emma.control.clock import FakeClock
from emma.control.controller import Controller
from emma.motion.preview import path_duration_s, preview_target

MODEL = default_model()


def follow(c: Controller, limit_s: float = 300.0) -> tuple[int, np.ndarray]:
    """Ticks until the arm rests at the path's end, and the commanded q11 of each tick."""
    q = []
    for n in range(1, round(limit_s * c.rate_hz)):
        state = c.run_ticks(1)
        q.append(state.q11_commanded)
        if state.path_ft is None and not state.dq_commanded.any():
            return n, np.array(q)
    raise AssertionError("the arm did not arrive")


@pytest.mark.parametrize(
    "offset_ft", [(1.5, 0.0, -1.0), (-3.0, 2.0, 2.0), (4.0, -6.0, 3.0), (0.3, 0.0, 0.0)]
)
def test_the_preview_is_the_path_the_controller_follows(offset_ft: tuple[float, ...]) -> None:
    ik = coarse_ik()
    c = Controller(MODEL, ik, clock=FakeClock())
    c.set_mode("robotic")
    state = c.run_ticks(2)
    target = np.asarray(state.tcp_commanded_ft) + np.asarray(offset_ft)
    preview = preview_target(
        ik,
        c._limiter,
        q11=state.q11_commanded,
        target_ft=target,
        tcp_speed_ft_s=c.settings.tcp_speed_ft_s,
        tcp_acceleration_ft_s2=c.settings.tcp_acceleration_ft_s2,
    )
    c.set_target(target)
    first = c.run_ticks(1)
    planned = first.path_ft
    ticks, q = follow(c)
    ticks += 1
    q = np.concatenate([np.asarray(state.q11_commanded)[None], first.q11_commanded[None], q])
    assert preview.reaches_target
    np.testing.assert_allclose(preview.end_ft, target, atol=1e-6)
    assert preview.distance_ft == pytest.approx(float(np.linalg.norm(offset_ft)), rel=1e-6)
    assert preview.length_ft >= preview.distance_ft - 1e-9
    assert planned is not None
    np.testing.assert_allclose(preview.path_ft[-1], planned[-1], atol=1e-9)
    # The joints' ranges are those the arm went through, to a fraction of a degree.
    went = q.max(axis=0) - q.min(axis=0)
    np.testing.assert_allclose(preview.joint_max - preview.joint_min, went, atol=np.radians(0.2))
    assert preview.largest_motion_rad == pytest.approx(float(went.max()), abs=np.radians(0.2))
    # The duration within 8 % of the follower's (it times the same profile; 1 to 2 % on
    # the table's paths, more where a start pose off the table is blended out).
    assert preview.duration_s == pytest.approx(ticks * c.dt, rel=0.08)


def test_the_duration_of_a_straight_stretch_is_its_trapezoid() -> None:
    s = np.linspace(0.0, 3.0, 301)
    q = np.zeros((301, 2))  # joints that do not move: only the TCP's limits count
    # 0.5 ft/s² to 0.75 ft/s takes 1.5 s and 0.5625 ft, twice; 1.875 ft at full speed.
    expected = 2 * 1.5 + 1.875 / 0.75
    duration = path_duration_s(
        s, q, v_max=np.ones(2), a_max=np.ones(2), tcp_speed_ft_s=0.75, tcp_acceleration_ft_s2=0.5
    )
    assert duration == pytest.approx(expected, rel=1e-6)
    # A joint that must turn 1 rad per ft at most 0.9 * 0.1 rad/s caps the speed at 0.09.
    q[:, 0] = s
    slow = path_duration_s(
        s, q, v_max=np.array([0.1, 1.0]), a_max=np.array([10.0, 10.0]),
        tcp_speed_ft_s=0.75, tcp_acceleration_ft_s2=0.5,
    )  # fmt: skip
    assert slow == pytest.approx(3.0 / 0.09, rel=0.02)
