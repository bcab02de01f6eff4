"""Paths: straight in cylindrical coordinates, routed through reached cells, time-scaled."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _ik_tables import holed_table, trained_table, with_seam

from emma import NonFiniteError, ShapeError, TableIK, default_model
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT
from emma.motion.paths import joint_rates, plan_path, time_scale, to_cylindrical

MODEL = default_model()
INCH = 1.0 / 12.0
POSITIONING = list(FIRST_JOINT_OF_INDEPENDENT[:10])


@pytest.fixture(scope="module")
def ik() -> TableIK:
    """IK of a trained coarse table (x 22..34, z 8..26 ft) with a hole of unreached nodes
    (x 26..28, z 14..16 ft)."""
    return TableIK(MODEL, holed_table())


def at(r: float, z: float, phi_deg: float = 0.0) -> np.ndarray:
    """A world point from cylindrical coordinates (ft, ft, deg)."""
    phi = math.radians(phi_deg)
    return np.array([r * math.cos(phi), r * math.sin(phi), z])


def start_q(ik: TableIK, point: np.ndarray) -> np.ndarray:
    result = ik.solve(point)
    assert bool(result.ok)
    return result.q


def samples(path, n: int = 2001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    s = np.linspace(0.0, path.length_ft, n)
    return s, path.point_at(s), path.q_at(s)


def test_a_straight_path_is_straight_in_cylindrical_coordinates(ik: TableIK) -> None:
    a, b = at(33.0, 24.0, 10.0), at(23.0, 20.0, 60.0)
    path = plan_path(ik, start_q(ik, a), b)
    assert not path.routed and path.reaches_target
    s, points, q = samples(path)
    np.testing.assert_allclose(points[0], a, atol=1e-9)
    np.testing.assert_allclose(points[-1], b, atol=1e-9)
    rzphi = to_cylindrical(points)
    fraction = (rzphi - rzphi[0]) / (rzphi[-1] - rzphi[0])
    np.testing.assert_allclose(fraction, fraction[:, :1].repeat(3, axis=1), atol=1e-9)
    # s is feet of TCP travel.
    travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    np.testing.assert_allclose(travelled, s, atol=1e-3)
    np.testing.assert_allclose(MODEL.tcp(q), points, atol=0.001 * INCH)
    np.testing.assert_allclose(path.waypoints_q, path.q_at(path.waypoints_s))
    assert path.max_error_ft < 0.001 * INCH


def test_path_configurations_are_continuous_and_start_at_the_arm(ik: TableIK) -> None:
    a, b = at(31.0, 22.0, -20.0), at(31.5, 9.0, 35.0)
    q0 = start_q(ik, a)
    path = plan_path(ik, q0, b)
    steps = []
    for n in (401, 4001):
        _, _, q = samples(path, n)
        np.testing.assert_allclose(q[0], q0, atol=1e-12)
        steps.append(np.abs(np.diff(q, axis=0)).max())
    assert steps[0] / steps[1] > 7.0


def test_a_start_off_the_table_answer_is_blended_out_with_the_tcp_on_the_path(
    ik: TableIK,
) -> None:
    q11 = MODEL.reduce(start_q(ik, at(32.0, 16.0)))
    q11[[5, 7, 9]] += (0.08, -0.1, 0.25)  # yaws and wrist moved in teleop
    q0 = MODEL.expand(q11)
    path = plan_path(ik, q0, at(30.5, 10.0, 15.0))
    _, points, q = samples(path)
    np.testing.assert_allclose(q[0], q0, atol=1e-12)
    np.testing.assert_allclose(MODEL.tcp(q), points, atol=0.001 * INCH)
    table_answer = ik.solve(points[-1]).q
    np.testing.assert_allclose(q[-1], table_answer, atol=1e-12)


def test_a_start_outside_the_reached_cells_enters_them_in_joint_space(ik: TableIK) -> None:
    # A legal configuration whose TCP is in the hole (from the table without the hole).
    q0 = TableIK(MODEL, trained_table()).solve(at(27.0, 15.0)).q
    assert not ik.contains(MODEL.tcp(q0))
    target = at(32.0, 22.0, 20.0)
    path = plan_path(ik, q0, target)
    assert path.entry_ft > 0 and path.reaches_target
    _, points, q = samples(path, 4001)
    np.testing.assert_allclose(q[0], q0, atol=1e-12)
    np.testing.assert_allclose(points[-1], target, atol=1e-9)
    assert np.abs(np.diff(q, axis=0)).max() < 0.01  # no jump where the entry ends
    after = np.linspace(path.entry_ft, path.length_ft, 500)
    np.testing.assert_allclose(MODEL.tcp(path.q_at(after)), path.point_at(after), atol=0.001 * INCH)


def test_the_mast_goes_round_instead_of_crossing_180_degrees(ik: TableIK) -> None:
    path = plan_path(ik, start_q(ik, at(30.0, 20.0, 170.0)), at(30.0, 20.0, -170.0))
    _, _, q = samples(path)
    mast = np.degrees(q[:, 0])
    assert mast[0] == pytest.approx(170.0) and mast[-1] == pytest.approx(-170.0)
    assert np.all(np.diff(mast) < 0)  # monotone the long way round, through 0
    assert np.abs(mast).max() <= 180.0
    assert path.length_ft == pytest.approx(30.0 * math.radians(340.0), rel=1e-4)


def test_a_path_that_would_leave_the_reached_cells_goes_round_them(ik: TableIK) -> None:
    a, b = at(23.0, 15.0), at(33.0, 15.0)
    assert not ik.contains(at(27.0, 15.0))  # the straight line crosses the hole
    path = plan_path(ik, start_q(ik, a), b)
    assert path.routed and path.reaches_target
    _, points, q = samples(path, 4001)
    assert ik.contains(points).all()
    np.testing.assert_allclose(points[-1], b, atol=1e-9)
    np.testing.assert_allclose(MODEL.tcp(q), points, atol=0.001 * INCH)
    straight = np.linalg.norm(b - a)
    assert straight < path.length_ft < 2.0 * straight  # shortest route, corners cut


def test_a_path_goes_round_a_seam_of_the_table_when_it_can() -> None:
    # Nodes x 26..28 ft, z 8..18 ft in another (false) wrist shape: the cells round them
    # interpolate between two shapes (corners 40 deg apart), a seam.
    seamed = TableIK(MODEL, with_seam(trained_table(), (26.0, 28.0), (8.0, 18.0), 40.0))
    a, b = at(23.0, 12.0), at(32.0, 12.0)
    q0 = seamed.solve(a).q

    def wrist_step_deg(path) -> float:  # type: ignore[no-untyped-def]
        q = path.q_at(np.arange(0.0, path.length_ft, 0.01))
        return float(np.degrees(np.abs(np.diff(q[:, 17])).max()))

    straight = plan_path(seamed, q0, b, seam_deg=math.inf)
    assert not straight.routed
    path = plan_path(seamed, q0, b)
    assert path.routed and path.reaches_target
    _, points, _ = samples(path)
    assert points[:, 2].max() >= 20.0 - 1e-9  # over the seam, which ends at z 18 ft
    assert path.max_error_ft < 0.001 * INCH
    assert wrist_step_deg(path) < 0.1 * wrist_step_deg(straight)


def test_an_out_of_workspace_target_ends_at_the_nearest_reachable_point(ik: TableIK) -> None:
    target = at(50.0, 14.0, 30.0)
    path = plan_path(ik, start_q(ik, at(32.0, 14.0)), target)
    assert not path.reaches_target
    np.testing.assert_allclose(path.end_ft, ik.nearest(target), atol=1e-9)
    np.testing.assert_allclose(path.point_at(path.length_ft), path.end_ft, atol=1e-9)


def test_time_scaling_keeps_joints_and_tcp_within_their_limits(ik: TableIK) -> None:
    path = plan_path(ik, start_q(ik, at(33.0, 24.0, -40.0)), at(23.0, 9.0, 25.0))
    timing = time_scale(path, MODEL)
    q = path.q_at(timing.s)[:, POSITIONING]
    velocity, acceleration = joint_rates(q, timing.t)
    assert np.all(np.abs(velocity) <= MODEL.independent_velocity_limits[:10] * (1 + 1e-9))
    assert np.all(np.abs(acceleration) <= MODEL.independent_acceleration_limits[:10] * (1 + 1e-9))
    tcp_speed = np.linalg.norm(np.diff(path.point_at(timing.s), axis=0), axis=1) / np.diff(timing.t)
    assert tcp_speed.max() <= 0.75 * (1 + 1e-6)
    assert timing.sdot[0] == 0.0 and timing.sdot[-1] == 0.0
    assert timing.duration_s >= path.length_ft / 0.75
    t = np.linspace(0.0, timing.duration_s, 500)
    assert np.all(np.diff(timing.s_at(t)) >= 0)
    assert float(timing.s_at(timing.duration_s)) == pytest.approx(path.length_ft, abs=1e-9)
    slower = time_scale(path, MODEL, speed_scale=0.5)
    assert slower.duration_s > timing.duration_s


def test_bad_path_input_raises_named_errors(ik: TableIK) -> None:
    q0 = start_q(ik, at(32.0, 14.0))
    with pytest.raises(NonFiniteError):
        plan_path(ik, q0, np.array([np.nan, 0.0, 1.0]))
    with pytest.raises(ShapeError):
        plan_path(ik, q0[:10], at(30.0, 14.0))
    with pytest.raises(ShapeError):
        plan_path(ik, q0, np.zeros((2, 3)))
