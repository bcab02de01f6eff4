"""The limiter: worked examples with exact figures (positions, velocities, braking, clearance)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emma import default_model
from emma.motion.limiter import Limiter, LimiterSettings, stopping_speed

DT = 0.02
HOME = np.radians([0.0, 15.0, 25.0, 35.0, 25.0, 0.0, 20.0, 0.0, 0.0, 0.0, 10.0])
STAGE1 = 1


@pytest.fixture(scope="module")
def limiter() -> Limiter:
    return Limiter(default_model(), DT)


def _cosine(a: np.ndarray, b: np.ndarray) -> float:
    return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))


def test_when_at_upper_limit_and_pushed_outward_expect_zero_motion(limiter: Limiter) -> None:
    q = HOME.copy()
    q[STAGE1] = limiter.upper[STAGE1]
    request = np.zeros(11)
    request[STAGE1] = limiter.velocity_limits[STAGE1]
    out = limiter.apply(q, np.zeros(11), request)
    np.testing.assert_array_equal(out.q11, q)
    np.testing.assert_array_equal(out.dq11, np.zeros(11))
    assert "at limit: stage1_pitch" in out.limits


def test_when_at_upper_limit_and_pulled_inward_expect_motion(limiter: Limiter) -> None:
    q = HOME.copy()
    q[STAGE1] = limiter.upper[STAGE1]
    request = np.zeros(11)
    request[STAGE1] = -limiter.velocity_limits[STAGE1]
    out = limiter.apply(q, np.zeros(11), request)
    a = limiter.acceleration_limits[STAGE1]
    assert out.dq11[STAGE1] == pytest.approx(-a * DT, rel=1e-12)
    assert out.q11[STAGE1] == pytest.approx(limiter.upper[STAGE1] - a * DT * DT, rel=1e-12)
    assert "acceleration limit" in out.limits


def test_when_at_limit_outward_part_is_dropped_and_other_joints_move(limiter: Limiter) -> None:
    q = HOME.copy()
    q[STAGE1] = limiter.lower[STAGE1]
    request = np.zeros(11)
    request[STAGE1] = -0.01
    request[0] = 0.01
    out = limiter.apply(q, np.zeros(11), request)
    assert out.q11[STAGE1] == limiter.lower[STAGE1]
    assert out.dq11[0] > 0


def test_when_request_is_non_finite_expect_rejection_without_motion(limiter: Limiter) -> None:
    request = np.full(11, np.nan)
    request[0] = np.inf
    out = limiter.apply(HOME, np.zeros(11), request)
    np.testing.assert_array_equal(out.q11, HOME)
    np.testing.assert_array_equal(out.dq11, np.zeros(11))
    assert "non-finite command rejected" in out.limits


def test_when_request_exceeds_velocity_limits_expect_common_scale_keeps_direction(
    limiter: Limiter,
) -> None:
    request = np.array([3.0, -2.0, 1.0, 0.5, 4.0, -1.0, 0.2, 0.1, -5.0, 2.0, 1.0])
    # Start at the scaled velocity so that only the velocity limit binds.
    ratio = np.max(np.abs(request) / limiter.velocity_limits)
    dq = request / ratio
    q = np.clip(HOME, limiter.lower + 0.3, limiter.upper - 0.3)
    q[STAGE1:4] = np.radians(22.5)
    q[5] = 0.0
    out = limiter.apply(q, dq, request)
    assert "velocity limit" in out.limits
    assert _cosine(out.dq11, request) == pytest.approx(1.0, abs=1e-12)
    assert np.max(np.abs(out.dq11) / limiter.velocity_limits) == pytest.approx(1.0, rel=1e-12)


def test_when_acceleration_binds_expect_common_scale_keeps_direction(limiter: Limiter) -> None:
    request = limiter.velocity_limits * np.array([1, 1, -1, 1, 1, -1, 1, 1, 1, -1, 1]) * 0.9
    out = limiter.apply(HOME, np.zeros(11), request)
    assert "acceleration limit" in out.limits
    assert _cosine(out.dq11, request) == pytest.approx(1.0, abs=1e-12)
    ratios = np.abs(out.dq11) / (limiter.acceleration_limits * DT)
    assert ratios.max() == pytest.approx(1.0, rel=1e-12)


def test_stopping_speed_lands_exactly_on_the_end_point() -> None:
    a, distance = 0.5, 0.37
    position, speed = 0.0, float(stopping_speed(distance, a, DT))
    for _ in range(1000):
        new_speed = float(stopping_speed(distance - position, a, DT))
        assert new_speed >= speed - a * DT - 1e-12  # never brakes harder than a
        speed = new_speed
        position += speed * DT
        if speed == 0.0:
            break
    assert position == pytest.approx(distance, abs=1e-12)


def test_when_braking_the_stop_point_stays_put(limiter: Limiter) -> None:
    dq = limiter.velocity_limits * np.linspace(-1, 1, 11)
    q = HOME.copy()
    target = limiter.stop_point(q, dq)
    q = q + dq * DT
    for _ in range(200):
        dq = limiter.brake(dq)
        q = q + dq * DT
    np.testing.assert_allclose(q, target, atol=1e-12)
    assert not dq.any()


def test_when_moving_fast_towards_a_limit_expect_braking_without_overshoot(
    limiter: Limiter,
) -> None:
    q = HOME.copy()
    q[STAGE1] = math.radians(44.0)  # 1 deg from the upper limit at full speed: 0.5 deg to stop
    dq = np.zeros(11)
    dq[STAGE1] = limiter.velocity_limits[STAGE1]
    request = dq.copy()
    braked = False
    for _ in range(200):
        out = limiter.apply(q, dq, request)
        assert out.q11[STAGE1] <= limiter.upper[STAGE1]
        assert abs(out.dq11[STAGE1] - dq[STAGE1]) <= limiter.acceleration_limits[STAGE1] * DT * (
            1 + 1e-9
        )
        braked |= any(s.startswith("braking for joint limit") for s in out.limits)
        q, dq = out.q11, out.dq11
    assert braked
    assert dq[STAGE1] == 0.0
    assert limiter.upper[STAGE1] - q[STAGE1] < math.radians(0.01)


def test_when_jogging_down_to_the_floor_expect_slow_down_and_stop_above_the_legal_minimum(
    limiter: Limiter,
) -> None:
    q, dq = HOME.copy(), np.zeros(11)
    request = np.zeros(11)
    request[1:4] = -limiter.velocity_limits[1:4]
    margins, speeds, slowed = [], [], False
    for _ in range(1500):
        out = limiter.apply(q, dq, request)
        slowed |= any(s.startswith("clearance") for s in out.limits)
        q, dq = out.q11, out.dq11
        margins.append(limiter.margins(q)[0])
        speeds.append(np.max(np.abs(dq) / limiter.velocity_limits))
    margins_ft = np.array(margins)
    assert slowed
    assert margins_ft.min() >= 0.0  # never below the legal 0.25 ft from the tank
    assert margins_ft[-1] < 0.05  # it went nearly all the way down
    assert speeds[-1] < 1e-3  # and slowed to (almost) nothing
    # Inside the band the speed falls with the margin.
    band = LimiterSettings().tank_slowdown_ft
    inside = np.flatnonzero(margins_ft < band / 4)
    assert np.max(np.array(speeds)[inside]) < 0.5

    # Moving away from the floor is allowed at once.
    out = limiter.apply(q, dq, -request)
    assert limiter.margins(out.q11)[0] > limiter.margins(q)[0]
    assert not any(s.startswith("clearance") for s in out.limits)


def test_admissible_accepts_what_apply_passes_unchanged(limiter: Limiter) -> None:
    rng = np.random.default_rng(4)
    dq = limiter.velocity_limits * rng.uniform(-0.5, 0.5, 11)
    candidates = dq + limiter.acceleration_limits * DT * rng.uniform(-1.05, 1.05, (40, 11))
    ok = limiter.admissible(HOME, dq, candidates, limiter.margins(HOME))
    assert ok.any() and not ok.all()
    for v, passes in zip(candidates, ok, strict=True):
        out = limiter.apply(HOME, dq, v)
        unchanged = np.allclose(out.dq11, v, rtol=0, atol=1e-12)
        assert unchanged == passes
