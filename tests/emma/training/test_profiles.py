"""Constraint profiles and the vectorised training fitness."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emma import ConfigurationError, default_model
from emma.training.evaluation import SELF_CAP_FT, points_and_clearance
from emma.training.profiles import (
    HARD_OFFSET_FT,
    PROFILES,
    Profile,
    evaluate,
    expand10,
    get_profile,
)

MODEL = default_model()


def bent(h1: float = 20.0) -> np.ndarray:
    """Stage 1 at `h1` degrees, stages 2 and 3 at 20 degrees, the rest 0: q10 (rad)."""
    q = np.zeros(10)
    q[1:4] = np.radians([h1, 20.0, 20.0])
    return q


def test_named_profiles_are_found_and_unknown_names_listed() -> None:
    assert get_profile("default").stop_margin_deg == 2.0
    assert get_profile("default").stop_margin == "soft"
    assert get_profile(PROFILES["strict"]) is PROFILES["strict"]
    with pytest.raises(ConfigurationError, match="known: default"):
        get_profile("nonsense")


def test_profile_round_trips_through_plain_data_and_refuses_bad_values() -> None:
    profile = Profile(name="mine", gripper_down="hard", gripper_down_deg=20.0)
    assert Profile.from_dict(profile.to_dict()) == profile
    with pytest.raises(ConfigurationError, match=r"0 \.\. 10 deg"):
        Profile(stop_margin_deg=20.0)
    with pytest.raises(ConfigurationError, match="off, soft, hard"):
        Profile(tcp_lowest="sometimes")  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="allowed"):
        Profile.from_dict({"name": "x", "colour": "red"})


def test_expand10_matches_the_model_coupling() -> None:
    q10 = np.random.default_rng(1).uniform(-0.3, 0.3, (5, 10))
    np.testing.assert_array_equal(expand10(q10), MODEL.expand(q10))


def test_fast_clearance_agrees_with_the_clearance_module() -> None:
    rng = np.random.default_rng(2)
    q11 = rng.uniform(MODEL.independent_lower, MODEL.independent_upper, (2000, 11))
    q = MODEL.expand(q11)
    fast = points_and_clearance(MODEL, q)
    exact = MODEL.clearance(q)
    np.testing.assert_allclose(fast.points, MODEL.chain_points(q), atol=1e-12)
    np.testing.assert_allclose(fast.tank_ft, exact.tank_ft, atol=1e-12)
    np.testing.assert_allclose(fast.self_ft, np.minimum(exact.self_ft, SELF_CAP_FT), atol=1e-12)


def legal_pool(count: int = 4000) -> np.ndarray:
    """Legal random plane configurations q10 (mast 0), a fixed sample."""
    rng = np.random.default_rng(7)
    q = rng.uniform(MODEL.independent_lower[:10], MODEL.independent_upper[:10], (count, 10))
    q[:, 0] = 0.0
    return q[MODEL.is_legal(MODEL.expand(q))]


def test_fitness_is_the_distance_for_a_legal_configuration_off_the_stops() -> None:
    pool = legal_pool()
    lower, upper = MODEL.independent_lower[:10], MODEL.independent_upper[:10]
    off = ((pool[:, 1:] - lower[1:] > 0.1) & (upper[1:] - pool[:, 1:] > 0.1)).all(axis=1)
    q = pool[off][:1]
    tcp = MODEL.tcp(MODEL.expand(q))
    target = tcp + np.array([0.0, 0.0, 0.5])
    result = evaluate(MODEL, get_profile("default"), q, target)
    assert result.hard_ok[0]
    assert result.soft_ft[0] == 0.0
    assert result.fitness[0] == pytest.approx(0.5)
    assert result.distance_ft[0] == pytest.approx(0.5)


def test_illegal_configuration_loses_to_every_legal_one() -> None:
    # Hanging straight down, the arm goes 4 ft through the floor.
    hanging = np.zeros((1, 10))
    far = np.array([[36.0, 0.0, 29.0]])
    result = evaluate(MODEL, get_profile("default"), hanging, far)
    assert not result.hard_ok[0]
    assert result.tank_ft[0] < 0
    assert result.fitness[0] > HARD_OFFSET_FT
    assert not MODEL.is_legal(MODEL.expand(hanging))[0]


def test_stop_margin_costs_only_near_a_limit_and_grows_into_it() -> None:
    profile = get_profile("default")
    target = np.zeros((3, 3))
    q = np.stack([bent(h1=20.0), bent(h1=1.0), bent(h1=0.0)])
    soft = evaluate(MODEL, profile, q, target).soft_ft
    assert soft[0] == 0.0
    assert 0.0 < soft[1] < soft[2]
    assert soft[2] == pytest.approx(profile.stop_weight_ft_per_rad * math.radians(2.0))
    assert (evaluate(MODEL, get_profile("no-margin"), q, target).soft_ft == 0.0).all()


def test_tcp_lowest_profile_refuses_an_arm_dipping_below_the_tcp() -> None:
    pool = legal_pool()
    points = MODEL.chain_points(MODEL.expand(pool))
    dips = points[:, 1:-1, 2].min(axis=1) < points[:, -1, 2]
    q = np.stack([pool[dips][0], pool[~dips][0]])
    result = evaluate(MODEL, get_profile("tcp-lowest"), q, MODEL.tcp(MODEL.expand(q)))
    assert list(result.hard_ok) == [False, True]
    assert evaluate(MODEL, get_profile("default"), q, MODEL.tcp(MODEL.expand(q))).hard_ok.all()


def test_gripper_down_profile_measures_the_gripper_axis_angle() -> None:
    profile = Profile(name="down", gripper_down="hard", gripper_down_deg=30.0)
    pool = legal_pool()
    points = MODEL.chain_points(MODEL.expand(pool))
    axis = points[:, -1] - points[:, -2]
    angle = np.degrees(np.arccos(-axis[:, 2] / np.linalg.norm(axis, axis=1)))
    q = np.stack([pool[angle < 25.0][0], pool[angle > 35.0][0]])
    result = evaluate(MODEL, profile, q, MODEL.tcp(MODEL.expand(q)))
    assert list(result.hard_ok) == [True, False]


def test_evaluation_is_vectorised_row_by_row() -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(MODEL.independent_lower[:10], MODEL.independent_upper[:10], (50, 10))
    targets = rng.uniform(0.0, 30.0, (50, 3))
    profile = get_profile("strict")
    batch = evaluate(MODEL, profile, q, targets)
    for i in (0, 17, 49):
        one = evaluate(MODEL, profile, q[i : i + 1], targets[i : i + 1])
        assert one.fitness[0] == batch.fitness[i]
        assert one.hard_ok[0] == batch.hard_ok[i]
