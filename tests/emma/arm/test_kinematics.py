"""Forward kinematics and the TCP Jacobian: reference vectors, both kernel paths, invariants."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from emma import NonFiniteError, ShapeError, default_model
from emma.arm import _kernels
from emma.arm.kinematics import tcp_and_full_jacobian, tcp_and_jacobian
from emma.arm.spec import N_POSITIONING

MODEL = default_model()
VECTORS = json.loads((Path(__file__).parent / "fk_vectors.json").read_text())["cases"]
Q_VECTORS = np.radians([case["angles_deg"] for case in VECTORS])
POINTS_VECTORS = np.array([case["points_ft"] for case in VECTORS])

# Any angle at all, well beyond the limits: FK is defined everywhere.
angles20 = arrays(np.float64, (20,), elements=st.floats(-2 * math.pi, 2 * math.pi))
positioning10 = arrays(np.float64, (10,), elements=st.floats(-math.pi, math.pi))


@pytest.fixture
def numpy_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """Run the pure-numpy fallback, as with EMMA_NUMBA=0."""
    monkeypatch.setattr(_kernels, "AVAILABLE", False)


def _random_q(n: int, seed: int, *, spread: float = 1.0) -> np.ndarray:
    """n configurations, uniform over the limits widened by `spread` around their middle."""
    rng = np.random.default_rng(seed)
    middle, half = (MODEL.upper + MODEL.lower) / 2, (MODEL.upper - MODEL.lower) / 2
    return rng.uniform(middle - spread * half, middle + spread * half, (n, 20))


# ------------------------------------------------------------------ reference vectors


def test_chain_points_reproduce_fk_vectors_to_1e9_ft() -> None:
    np.testing.assert_allclose(MODEL.chain_points(Q_VECTORS), POINTS_VECTORS, rtol=0, atol=1e-9)


def test_tcp_reproduces_fk_vectors_to_1e9_ft() -> None:
    np.testing.assert_allclose(MODEL.tcp(Q_VECTORS), POINTS_VECTORS[:, -1], rtol=0, atol=1e-9)


def test_scalar_calls_reproduce_fk_vectors_one_by_one() -> None:
    for q, points in zip(Q_VECTORS, POINTS_VECTORS, strict=True):
        np.testing.assert_allclose(MODEL.chain_points(q), points, rtol=0, atol=1e-9)
        np.testing.assert_allclose(MODEL.tcp(q), points[-1], rtol=0, atol=1e-9)


def test_numpy_path_reproduces_fk_vectors_to_1e9_ft(numpy_path: None) -> None:
    np.testing.assert_allclose(MODEL.chain_points(Q_VECTORS), POINTS_VECTORS, rtol=0, atol=1e-9)
    np.testing.assert_allclose(MODEL.tcp(Q_VECTORS), POINTS_VECTORS[:, -1], rtol=0, atol=1e-9)


def test_arm_hangs_straight_down_at_zero_and_positive_pitch_bends_towards_plus_x() -> None:
    q = np.zeros(20)
    np.testing.assert_allclose(MODEL.tcp(q), [0.0, 0.0, 42.0 - 13 - 33 - 7.5 - 4.5 - 2], atol=0)
    q[1] = math.radians(10.0)
    assert MODEL.tcp(q)[0] > 0 and abs(MODEL.tcp(q)[1]) < 1e-12
    q[0] = math.radians(90.0)  # the mast carries the plane round: +x becomes +y
    assert MODEL.tcp(q)[1] > 0 and abs(MODEL.tcp(q)[0]) < 1e-12


# ------------------------------------------------------------------ the two kernel paths


def _everything(q: np.ndarray) -> dict[str, np.ndarray]:
    position, jac20 = tcp_and_full_jacobian(MODEL.arm, q)
    c = MODEL.clearance(q)
    return {
        "chain_points": MODEL.chain_points(q),
        "tcp": MODEL.tcp(q),
        "link_frames": MODEL.link_frames(q),
        "tcp_frame": MODEL.tcp_frame(q),
        "jacobian": MODEL.jacobian(q),
        "jacobian_tcp": position,
        "full_jacobian": jac20,
        "tank_ft": c.tank_ft,
        "self_ft": c.self_ft,
        "tank_link": c.tank_link,
        "tank_surface": c.tank_surface,
        "self_pair": c.self_pair,
    }


def test_numba_and_numpy_paths_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    if not _kernels.AVAILABLE:
        pytest.skip("numba is off (EMMA_NUMBA=0): there is only the numpy path")
    q = _random_q(500, seed=1, spread=2.0)
    compiled = _everything(q)
    monkeypatch.setattr(_kernels, "AVAILABLE", False)
    fallback = _everything(q)
    for name, value in compiled.items():
        np.testing.assert_allclose(value, fallback[name], rtol=0, atol=1e-11, err_msg=name)


def test_numpy_path_splits_large_batches_without_changing_them(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    if not _kernels.AVAILABLE:
        pytest.skip("numba is off (EMMA_NUMBA=0): there is only the numpy path")
    # More than one numpy chunk (4096 configurations for FK, 1024 for clearance), in a
    # batch shape of two axes.
    q = _random_q(2 * 2101, seed=5, spread=2.0).reshape(2, 2101, 20)
    compiled = _everything(q)
    monkeypatch.setattr(_kernels, "AVAILABLE", False)
    fallback = _everything(q)
    for name, value in compiled.items():
        assert value.shape == fallback[name].shape, name
        np.testing.assert_allclose(value, fallback[name], rtol=0, atol=1e-11, err_msg=name)


# ------------------------------------------------------------------ invariants


@settings(max_examples=100, deadline=None)
@given(q=angles20)
def test_fk_keeps_the_link_lengths(q: np.ndarray) -> None:
    points = MODEL.chain_points(q)
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=-1)
    np.testing.assert_allclose(lengths, MODEL.arm.link_lengths_ft, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(points[0], [0.0, 0.0, MODEL.arm.z_top_ft])


@settings(max_examples=100, deadline=None)
@given(q10=positioning10)
def test_jacobian_matches_central_finite_differences(q10: np.ndarray) -> None:
    q = MODEL.expand(q10)
    step = 1e-6
    shifted = q10 + step * np.eye(N_POSITIONING)[:, None, :] * np.array([1.0, -1.0])[:, None]
    # (10, 2, 10): each positioning joint moved up and down; the coupling moves its group.
    tcp = MODEL.tcp(MODEL.expand(shifted))
    finite = ((tcp[:, 0] - tcp[:, 1]) / (2 * step)).T
    np.testing.assert_allclose(MODEL.jacobian(q), finite, rtol=0, atol=1e-6)


@settings(max_examples=100, deadline=None)
@given(q=angles20)
def test_tcp_and_jacobian_returns_the_same_tcp_as_tcp(q: np.ndarray) -> None:
    position, jac = tcp_and_jacobian(MODEL.arm, q)
    np.testing.assert_allclose(position, MODEL.tcp(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(jac, MODEL.jacobian(q), rtol=0, atol=0)


@settings(max_examples=100, deadline=None)
@given(q=angles20)
def test_link_frames_and_tcp_frame_agree_with_chain_points(q: np.ndarray) -> None:
    points = MODEL.chain_points(q)
    T = MODEL.link_frames(q)
    R = T[:, :3, :3]
    np.testing.assert_allclose(
        R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_array_equal(T[:, 3], np.broadcast_to([0.0, 0.0, 0.0, 1.0], (12, 4)))
    # Each link starts at its chain point and runs its length along its local z.
    np.testing.assert_allclose(T[:, :3, 3], points[:-1], atol=1e-12)
    lengths = np.asarray(MODEL.arm.link_lengths_ft)[:, None]
    np.testing.assert_allclose(T[:, :3, 3] + lengths * R[:, :, 2], points[1:], atol=1e-12)
    T_world_tcp = MODEL.tcp_frame(q)
    np.testing.assert_allclose(T_world_tcp[:3, :3], R[-1], atol=0)
    np.testing.assert_allclose(T_world_tcp[:3, 3], points[-1], atol=0)
    np.testing.assert_array_equal(T_world_tcp[3], [0.0, 0.0, 0.0, 1.0])


def test_mast_frame_points_down_after_the_half_turn() -> None:
    T_world_mast = MODEL.link_frames(np.zeros(20))[0]
    np.testing.assert_array_equal(T_world_mast[:3, :3], np.diag([1.0, -1.0, -1.0]))


def test_batch_shape_leads_in_every_function() -> None:
    q = _random_q(6, seed=2).reshape(2, 3, 20)
    assert MODEL.chain_points(q).shape == (2, 3, 13, 3)
    assert MODEL.tcp(q).shape == (2, 3, 3)
    assert MODEL.link_frames(q).shape == (2, 3, 12, 4, 4)
    assert MODEL.tcp_frame(q).shape == (2, 3, 4, 4)
    assert MODEL.jacobian(q).shape == (2, 3, 3, 10)
    np.testing.assert_array_equal(MODEL.tcp(q)[1, 2], MODEL.tcp(q[1, 2]))
    assert MODEL.tcp(np.zeros((0, 20))).shape == (0, 3)
    assert MODEL.chain_points(np.zeros(20).tolist()).shape == (13, 3)  # lists are fine


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    "function", ["chain_points", "tcp", "link_frames", "tcp_frame", "jacobian", "clearance"]
)
@pytest.mark.parametrize(
    "bad", [np.zeros(19), np.zeros((4, 21)), np.float64(0.0), np.zeros((20, 0))]
)
def test_wrong_shapes_raise_shape_error_saying_what_is_allowed(
    function: str, bad: np.ndarray
) -> None:
    with pytest.raises(ShapeError, match=r"q must have shape \(\.\.\., 20\); got"):
        getattr(MODEL, function)(bad)


@pytest.mark.parametrize(
    "function", ["chain_points", "tcp", "link_frames", "jacobian", "clearance"]
)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_angles_raise_non_finite_error(function: str, value: float) -> None:
    q = np.zeros((3, 20))
    q[1, 7] = value
    with pytest.raises(NonFiniteError, match="q holds NaN or infinite values"):
        getattr(MODEL, function)(q)


def test_non_finite_angles_are_caught_in_large_batches_too() -> None:
    q = np.zeros((1000, 20))
    q[-1, -1] = math.nan
    with pytest.raises(NonFiniteError):
        MODEL.tcp(q)


def test_text_instead_of_angles_raises_shape_error() -> None:
    with pytest.raises(ShapeError, match="q must be an array of numbers"):
        MODEL.tcp(["a"] * 20)
