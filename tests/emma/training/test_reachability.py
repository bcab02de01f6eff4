"""The second method: least squares from random starts, and the reasons it reports."""

from __future__ import annotations

import numpy as np
import pytest

from emma import default_model
from emma.tables.table import Reason
from emma.training.profiles import expand10, get_profile
from emma.training.reachability import geometric_screen, least_joint_change, second_opinion

MODEL = default_model()
PLANE = np.arange(10) > 0  # the mast is fixed on plane tables
TOLERANCE_FT = 1.0 / 12.0


def opinion(targets: list[list[float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    points = np.array(targets, dtype=float)
    result = second_opinion(
        MODEL,
        get_profile("default"),
        points,
        np.zeros((len(points), 10)),
        PLANE,
        tolerance_ft=TOLERANCE_FT,
        restarts=4,
        seed=0,
    )
    assert result.fk_evaluations > 0
    return result.q10, result.reason, result.distance_ft


def test_reachable_node_is_reached_by_a_legal_configuration() -> None:
    q10, reason, _ = opinion([[25.0, 0.0, 10.0]])
    assert reason[0] == Reason.REACHED
    q = expand10(q10)
    assert MODEL.is_legal(q)[0]
    assert np.linalg.norm(MODEL.tcp(q)[0] - [25.0, 0.0, 10.0]) <= TOLERANCE_FT
    assert q10[0, 0] == 0.0  # the mast stayed where the plane table has it


def test_node_beyond_the_arm_is_out_of_reach_and_near_the_mast_barred_by_limits() -> None:
    # 60 ft from the mast's end is beyond the arm's 47 ft; (15, 29) is within its length
    # but the stage pitches (0..45 deg) cannot bring the TCP back that close to the mast.
    _, reason, distance = opinion([[60.0, 0.0, 10.0], [15.0, 0.0, 29.0]])
    assert list(reason) == [Reason.OUT_OF_REACH, Reason.JOINT_LIMITS]
    assert (distance > TOLERANCE_FT).all()


def test_node_hugging_the_floor_is_barred_by_tank_clearance() -> None:
    # The gripper tip is the end of a 0.2 ft capsule that must keep 0.25 ft off the floor.
    _, reason, _ = opinion([[30.0, 0.0, 0.2]])
    assert reason[0] == Reason.TANK_CLEARANCE


def test_geometric_screen_puts_the_tcp_on_a_reachable_target_from_random_starts() -> None:
    targets = np.array([[25.0, 0.0, 10.0], [33.0, 0.0, 20.0]])
    q, distance, evaluations = geometric_screen(
        MODEL, targets, np.zeros((2, 10)), PLANE, np.random.default_rng(0), starts=8
    )
    assert q.shape == (2, 8, 10) and distance.shape == (2, 8)
    assert (distance.min(axis=1) < 1e-6).all()
    best = q[np.arange(2), distance.argmin(axis=1)]
    np.testing.assert_allclose(MODEL.tcp(expand10(best)), targets, atol=1e-6)
    assert (q[..., 0] == 0.0).all()
    assert evaluations > 0


def test_the_least_joint_change_to_a_target_is_found_and_bounds_every_path_there() -> None:
    model = default_model()
    origin = np.radians([0.0, 20.0, 30.0, 30.0, 10.0, 0.0, 10.0, 0.0, 0.0, 10.0])
    # A target that one joint's turn of 6 deg reaches: spread over the joints, far less
    # (1.17 deg), the same from that turn and from a start 10 deg off in three joints.
    turned = origin.copy()
    turned[3] += np.radians(6.0)
    target = model.tcp(expand10(turned))
    far = origin + np.radians([0.0, 10.0, 10.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    change = least_joint_change(model, origin[None], target[None], far[None, None])[0]
    assert np.radians(0.5) < change < np.radians(3.0)
    again = least_joint_change(model, origin[None], target[None], turned[None, None])[0]
    assert again == pytest.approx(change, abs=1e-6)
    # Its own TCP: no change; a target out of the arm's reach: none found (NaN).
    assert least_joint_change(
        model, origin[None], model.tcp(expand10(origin))[None], origin[None, None]
    )[0] == pytest.approx(0.0, abs=1e-9)
    out_of_reach = np.array([[200.0, 0.0, 10.0]])
    assert np.isnan(least_joint_change(model, origin[None], out_of_reach, far[None, None])[0])


def test_the_floor_in_time_weighs_each_joint_by_its_velocity_limit() -> None:
    # The 6 deg turn of a slow joint (stage 3, 4 deg/s): in the limiter's time the floor
    # leans on the fast joints, so it is well under what the radians' floor takes at the
    # slowest limit, and never under it at the fastest.
    model = default_model()
    origin = np.radians([0.0, 20.0, 30.0, 30.0, 10.0, 0.0, 10.0, 0.0, 0.0, 10.0])
    turned = origin.copy()
    turned[3] += np.radians(6.0)
    target = model.tcp(expand10(turned))[None]
    limits = model.independent_velocity_limits[:10]
    rad = least_joint_change(model, origin[None], target, turned[None, None])[0]
    seconds = least_joint_change(model, origin[None], target, turned[None, None], limits)[0]
    assert rad / limits.max() - 1e-9 <= seconds < 0.9 * rad / limits.min()
    assert seconds < np.radians(6.0) / limits[3]  # far less than the one joint's turn
