"""The arm's exact symmetries (wrist flip, mirror) and the co-evolution's twin moves."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from emma import default_model
from emma.arm.model import Model
from emma.arm.symmetry import (
    MAST,
    PLANE_JOINTS,
    WRIST_PITCH,
    WRIST_ROLL,
    flip_wrist,
    mirror,
    mirror_preserves_legality,
    twins,
)
from emma.arm.tank import Box, TankConfig, WasteSurface
from emma.training.coevolution import Neighbourhood, twin_pass
from emma.training.es import Batch, polish
from emma.training.profiles import expand10, get_profile

MODEL = default_model()
LOWER = np.asarray(MODEL.independent_lower[:10])
UPPER = np.asarray(MODEL.independent_upper[:10])
PLANE = np.arange(10) > 0


def random_q10(seed: int, count: int = 64) -> np.ndarray:
    """Configurations uniform in the limits (the mast included)."""
    return np.random.default_rng(seed).uniform(LOWER, UPPER, (count, 10))


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_wrist_flip_moves_no_chain_point_and_keeps_the_limits(seed: int) -> None:
    q10 = random_q10(seed)
    twin = flip_wrist(q10)
    np.testing.assert_allclose(
        MODEL.chain_points(expand10(twin)), MODEL.chain_points(expand10(q10)), atol=1e-12
    )
    before, after = MODEL.clearance(expand10(q10)), MODEL.clearance(expand10(twin))
    np.testing.assert_allclose(after.tank_ft, before.tank_ft, atol=1e-12)
    np.testing.assert_allclose(after.self_ft, before.self_ft, atol=1e-12)
    assert MODEL.within_limits(expand10(twin)).all()
    np.testing.assert_allclose(np.abs(twin[:, WRIST_ROLL] - q10[:, WRIST_ROLL]), math.pi)
    np.testing.assert_array_equal(twin[:, WRIST_PITCH], -q10[:, WRIST_PITCH])
    np.testing.assert_allclose(flip_wrist(twin), q10, atol=1e-12)  # an involution


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(-math.pi, math.pi))
def test_mirror_reflects_the_chain_in_its_plane_and_keeps_the_clearances(
    seed: int, plane_rad: float
) -> None:
    q10 = random_q10(seed)
    q10[:, MAST] = plane_rad + np.random.default_rng(seed).uniform(-0.3, 0.3, len(q10))
    twin = mirror(q10, plane_rad)
    points = MODEL.chain_points(expand10(q10))
    mirrored = MODEL.chain_points(expand10(twin))
    # Reflection in the vertical plane through the z axis at azimuth plane_rad.
    normal = np.array([-math.sin(plane_rad), math.cos(plane_rad), 0.0])
    reflected = points - 2.0 * (points @ normal)[..., None] * normal
    np.testing.assert_allclose(mirrored, reflected, atol=1e-9)
    before, after = MODEL.clearance(expand10(q10)), MODEL.clearance(expand10(twin))
    np.testing.assert_allclose(after.tank_ft, before.tank_ft, atol=1e-9)
    np.testing.assert_allclose(after.self_ft, before.self_ft, atol=1e-9)
    np.testing.assert_allclose(mirror(twin, plane_rad), q10, atol=1e-12)


def test_mirror_of_a_plane_configuration_keeps_its_distance_to_a_node_on_the_plane() -> None:
    q10 = random_q10(7)
    q10[:, MAST] = 0.0
    node = np.array([25.0, 0.0, 10.0])
    distance = np.linalg.norm(MODEL.tcp(expand10(q10)) - node, axis=-1)
    twin_distance = np.linalg.norm(MODEL.tcp(expand10(mirror(q10))) - node, axis=-1)
    np.testing.assert_allclose(twin_distance, distance, atol=1e-9)
    assert (mirror(q10)[:, MAST] == 0.0).all()
    np.testing.assert_array_equal(mirror(q10)[:, list(PLANE_JOINTS)], -q10[:, list(PLANE_JOINTS)])


def test_twins_are_the_configuration_its_flip_its_mirror_and_their_mirror() -> None:
    q10 = random_q10(3, 5)
    all_four = twins(q10)
    assert all_four.shape == (5, 4, 10)
    np.testing.assert_array_equal(all_four[:, 0], q10)
    np.testing.assert_array_equal(all_four[:, 1], flip_wrist(q10))
    np.testing.assert_array_equal(all_four[:, 2], mirror(q10))
    np.testing.assert_array_equal(all_four[:, 3], mirror(flip_wrist(q10)))
    assert twins(q10, with_mirror=False).shape == (5, 2, 10)


def test_mirror_is_offered_only_in_a_tank_without_obstacles() -> None:
    assert mirror_preserves_legality(MODEL)
    box = Box("crate", (20.0, 5.0, 1.5), (2.0, 2.0, 3.0))
    assert not mirror_preserves_legality(Model(tank=TankConfig(obstacles=(box,))))
    waste = WasteSurface((-38.0, -38.0), 38.0, np.ones((3, 3)))
    assert not mirror_preserves_legality(Model(tank=TankConfig(waste=waste)))


def three_nodes_out_of_the_plane() -> Batch:
    """Three neighbouring plane nodes solved on one branch with the arm out of its plane."""
    targets = np.array([[24.0, 0.0, 12.0], [25.0, 0.0, 12.0], [26.0, 0.0, 12.0]])
    start = np.radians([0.0, 5.0, 25.0, 35.0, 10.0, 8.0, 15.0, -12.0, 40.0, 30.0])
    batch = Batch(MODEL, get_profile("default"), targets, PLANE, np.repeat(start[None], 3, 0))
    polish(batch, np.arange(3), 40, 0.5)
    assert batch.reached(1e-6).all()
    assert (np.abs(batch.q[:, list(PLANE_JOINTS)]) > np.radians(3.0)).all()
    return batch


def test_twin_pass_brings_a_mirrored_and_a_flipped_node_back_to_their_neighbours() -> None:
    batch = three_nodes_out_of_the_plane()
    solved = batch.q.copy()
    # The middle node moves first (colour 0), its neighbours stay fixed meanwhile.
    hood = Neighbourhood(
        np.array([[-1, 1], [0, 2], [1, -1]]), np.array([1, 0, 1]), np.ones(3, dtype=bool)
    )
    for twin in (mirror(solved[1]), flip_wrist(solved[1]), mirror(flip_wrist(solved[1]))):
        result = batch.evaluate(twin[None], np.array([1]))
        batch.commit(np.array([1]), twin[None], result, np.ones(1, dtype=bool))
        # The twin reaches the node as well as the solution did: only the neighbours tell.
        assert batch.distance_ft[1] <= 1e-6 and batch.hard_ok[1]
        moved = twin_pass(batch, hood, np.zeros(3), with_mirror=True, keep_within_ft=1e-3)
        assert moved == 1
        np.testing.assert_allclose(batch.q, solved, atol=1e-12)
    assert twin_pass(batch, hood, np.zeros(3), with_mirror=True, keep_within_ft=1e-3) == 0
