"""Table IK at its workspace edge: answers beyond the reached cells, nearest points."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
from _ik_tables import holed_table
from scipy.ndimage import label

from emma import TableIK, default_model, load_table
from emma.arm import _kernels as core_kernels
from emma.arm.kinematics import wrap_angle
from emma.ik.table_ik import EXTRAPOLATED, OUT_OF_WORKSPACE
from emma.motion.paths import plan_path
from emma.training.reachability import nearest_legal

MODEL = default_model()
INCH = 1.0 / 12.0
STEP_FT = 0.1 * INCH
DEFAULT_TABLE = Path(__file__).resolve().parents[3] / "tables" / "default.npz"

# The holed table's hole: nodes x 26..28, z 14..16 ft unreached (all reachable). The cell
# x 24..26, z 12..14 keeps the triangle of its corners (24, 12), (26, 12), (24, 14): its
# edge x + z = 38 faces the hole.
EDGE_POINT = np.array([25.0, 13.0])
EDGE_NORMAL = np.array([1.0, 1.0]) / np.sqrt(2.0)


@pytest.fixture(scope="module")
def ik() -> TableIK:
    return TableIK(MODEL, holed_table())


@cache
def default_ik() -> TableIK:
    return TableIK(MODEL, load_table(DEFAULT_TABLE, MODEL))


def world(rz: np.ndarray, phi: float) -> np.ndarray:
    """World points `(..., 3)` from (r, z) `(..., 2)` (ft) at azimuth phi (rad)."""
    rz = np.asarray(rz, dtype=float)
    return np.stack([rz[..., 0] * np.cos(phi), rz[..., 0] * np.sin(phi), rz[..., 1]], axis=-1)


def straight(a: np.ndarray, b: np.ndarray, phi: float, step_ft: float = STEP_FT) -> np.ndarray:
    """World points from (r, z) a to b every step_ft, at azimuth phi."""
    n = int(np.ceil(np.linalg.norm(b - a) / step_ft)) + 1
    t = np.linspace(0.0, 1.0, n)[:, None]
    return world(a + t * (b - a), phi)


def assert_legal_and_exact(ik: TableIK, targets: np.ndarray, q: np.ndarray) -> None:
    MODEL.reduce(q)  # raises CouplingError if a coupling were broken
    assert MODEL.within_limits(q).all()
    assert MODEL.is_legal(q).all()
    assert np.linalg.norm(MODEL.tcp(q) - targets, axis=-1).max() < 1e-5 * INCH


# ------------------------------------------------------------------ beyond the hull


def test_a_target_just_outside_the_hull_is_answered_legal_and_exact(ik: TableIK) -> None:
    outside = np.array([EDGE_POINT + d * EDGE_NORMAL for d in (0.01, 0.1, 0.3)])
    targets = np.concatenate([world(outside, 0.4), world(np.array([[27.0, 15.0]]), -2.0)])
    hull_only = TableIK(MODEL, ik.table, extrapolate=False).solve(targets)
    assert list(hull_only.reason) == [OUT_OF_WORKSPACE] * 4  # what the hull alone says
    result = ik.solve(targets)
    assert result.ok.all() and result.extrapolated.all()
    assert list(result.cell_note) == [EXTRAPOLATED] * 4 and not result.partial.any()
    np.testing.assert_allclose(result.hull_distance_ft[:3], [0.01, 0.1, 0.3], atol=1e-9)
    assert result.hull_distance_ft[3] > 1.0  # the middle of the hole
    np.testing.assert_array_equal(result.nearest_ft, targets)
    assert result.error_ft.max() < 1e-5 * INCH
    assert_legal_and_exact(ik, targets, result.q)


def test_the_default_tables_refusals_that_a_legal_arm_reaches_are_answered() -> None:
    # Targets the committed table refused although the exhaustive search reaches them:
    # by the floor near the mast and high by the mast, next to unreached nodes.
    rz = np.array([[16.99, 3.3], [16.4, 14.89], [19.23, 25.57]])
    targets = world(rz, 1.1)
    ik = default_ik()
    assert not TableIK(MODEL, ik.table, extrapolate=False).solve(targets).ok.any()
    result = ik.solve(targets)
    assert result.ok.all() and result.extrapolated.all()
    assert_legal_and_exact(ik, targets, result.q)


def test_the_answer_is_continuous_across_the_hull_boundary(ik: TableIK) -> None:
    a, b = EDGE_POINT - 0.5 * EDGE_NORMAL, EDGE_POINT + 0.6 * EDGE_NORMAL
    result = ik.solve(straight(a, b, 0.9))
    assert result.ok.all()
    beyond = result.extrapolated
    assert beyond[-1] and not beyond[0]
    outside = beyond[1:] | beyond[:-1]  # the steps beyond the hull and the one across it
    # Per 0.1-in TCP step: the largest joint step (rad), and the time the slowest joint
    # needs for it at its velocity limit (s), which is what the limiter sees.
    dq = np.abs(np.diff(result.q, axis=0))
    seconds = (dq / MODEL.velocity_limits).max(axis=1)
    inside_rad, inside_s = [dq[~outside].max()], [seconds[~outside].max()]
    rng = np.random.default_rng(0)
    for _ in range(10):  # straight paths through the reached cells
        start = np.array([rng.uniform(23.0, 33.0), rng.uniform(9.0, 25.0)])
        turn = rng.uniform(0.0, 2.0 * np.pi)
        end = start + 0.25 * np.array([np.cos(turn), np.sin(turn)])
        path = ik.solve(straight(start, end, rng.uniform(-np.pi, np.pi)))
        if path.ok.all() and not path.extrapolated.any():
            step = np.abs(np.diff(path.q, axis=0))
            inside_rad.append(step.max())
            inside_s.append((step / MODEL.velocity_limits).max())
    assert len(inside_rad) > 5
    # Beyond the hull the refinement moves the fast joints rather than the slow ones: no
    # slower for the limiter than inside, and in radians within 1.5 times the inside's.
    assert seconds[outside].max() <= max(inside_s)
    assert dq[outside].max() <= 1.5 * max(inside_rad)


NO_LAYER = pytest.mark.skipif(
    not core_kernels.AVAILABLE, reason="numba is off: no edge layer unless asked for"
)


@NO_LAYER
def test_the_edge_layer_gives_the_unreached_nodes_legal_configurations() -> None:
    ik = default_ik()
    table = ik.table
    layer = ik.edge_layer
    assert layer.shape == table.shape and not (layer & table.reached).any()
    assert layer.sum() == (~table.reached).sum()  # every unreached node of this table
    # Their configurations (the mast turned off the plane, where the nodes lie): legal.
    q = ik.interpolate(table.nodes[layer])
    assert MODEL.is_legal(q).all()
    assert np.abs(q[:, 0]).max() > 0.0  # some reach out of the plane
    assert not TableIK(MODEL, table, extrapolate=False).edge_layer.any()
    assert not TableIK(MODEL, table, edge_layer=False).edge_layer.any()
    # The uncompiled IK shares the compiled layer (one layer per table in a process).
    slow = TableIK(MODEL, table, use_kernels=False)
    np.testing.assert_array_equal(slow.edge_layer, layer)
    # Computed once per table and settings: a second IK of the same table shares it.
    again = TableIK(MODEL, load_table(DEFAULT_TABLE, MODEL))
    np.testing.assert_array_equal(again.interpolate(table.nodes[layer]), q)


@pytest.mark.skipif(not core_kernels.AVAILABLE, reason="numba is off")
def test_building_the_edge_layer_compiles_the_continuation_once(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    # Another signature would compile in the controller process when a world edit builds
    # an IK there, holding the GIL while the tick waits (see test_limiter_signature.py).
    from emma.ik import _ik_kernels

    # The default table's layer holds joints within bounds for some nodes (a second call
    # of the kernel); another seam bound makes it a layer of its own, not the cached one,
    # and an empty cache folder makes this process build it (not read an earlier run's).
    monkeypatch.setenv("EMMA_CACHE_DIR", str(tmp_path))
    TableIK(MODEL, default_ik().table, seam_deg=29.5)
    assert len(_ik_kernels.extend_kernel.signatures) == 1


@NO_LAYER
def test_each_piece_of_the_default_tables_edge_layer_leaves_the_plane_to_one_side() -> None:
    # Neighbouring layer nodes on opposite sides made the cells between them interpolate
    # the mast back through the plane, out of reach: answers fell to the continuation and
    # jumped (30 deg at r 16.24, z 17.61 ft). Each face-connected piece is on one side.
    ik = default_ik()
    layer = ik.edge_layer
    mast = ik.interpolate(ik.table.nodes)[..., 0]  # the mast off the plane (azimuth 0)
    pieces, count = label(layer)  # face-connected
    assert count == 2  # by the mast low down, and by the mast high up
    for piece in range(1, count + 1):
        off = mast[pieces == piece]
        assert (off < 0).all() or (off > 0).all(), np.degrees(off)
    q = ik.interpolate(ik.table.nodes[layer])
    assert MODEL.is_legal(q).all()  # the mirrored twins too


@NO_LAYER
@pytest.mark.parametrize("use_kernels", [True, False])
def test_out_there_the_mast_turns_on_past_its_half_turn(use_kernels: bool) -> None:
    # A plane table answers the same at every azimuth, the mast turned with it. Beyond the
    # hull the mast also turns off the azimuth: at azimuth -176.3 deg it passes -180 deg and
    # must go on from 180 (it was held at -180: a 0.31 deg jump on the path).
    ik = TableIK(MODEL, default_ik().table, use_kernels=use_kernels)
    target = np.array([16.5357, 17.9584])
    hull = ik.nearest_grid(target)
    out = (target - hull) / np.linalg.norm(target - hull)
    turns = np.radians([0.4, -176.2866])
    q = [ik.solve(straight(hull - 0.3 * out, target, phi)).q for phi in turns]
    np.testing.assert_allclose(q[1][:, 1:], q[0][:, 1:], atol=1e-7)
    mast = wrap_angle(q[1][:, 0] - q[0][:, 0] - (turns[1] - turns[0]))
    np.testing.assert_allclose(mast, 0.0, atol=1e-7)
    assert np.degrees(q[1][:, 0]).min() < -179.0 and np.degrees(q[1][:, 0]).max() > 179.0


@NO_LAYER
def test_in_the_edge_layers_cells_the_kernels_and_the_uncompiled_loop_agree() -> None:
    # There a plane table's refinement frees the mast, weighted by the layer corners' share
    # of the interpolation: inside the hull of the reached corners and beyond it.
    ik = default_ik()
    rz = np.array([[16.7, 13.2], [16.5, 14.5], [16.24, 17.61], [18.4, 22.71], [15.8, 3.0]])
    targets = world(rz, -0.7)
    fast = ik.solve(targets)
    slow = TableIK(MODEL, ik.table, use_kernels=False).solve(targets)
    assert fast.ok.all() and list(fast.extrapolated) == [False, True, True, True, True]
    np.testing.assert_array_equal(fast.reason, slow.reason)
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-9)
    assert np.abs(fast.q[:, 0] + 0.7).max() > np.radians(1.0)  # the mast off the azimuth


@NO_LAYER
@pytest.mark.parametrize(
    "rz", [(16.4, 14.89), (19.23, 25.57), (18.5, 22.7), (16.24, 17.61), (16.54, 17.96)]
)
def test_out_to_the_default_tables_edge_the_answer_is_continuous(rz: tuple[float, float]) -> None:
    # From 0.3 ft inside the reached cells out to a target beyond them, by the mast and
    # high up: every answer exact, and the joint steps shrink with the TCP steps (a
    # continuous map: 10 times shorter steps, about 10 times smaller joint steps).
    ik = default_ik()
    target = np.array(rz)
    hull = ik.nearest_grid(target)
    out = (target - hull) / np.linalg.norm(target - hull)
    path = straight(hull - 0.3 * out, target, 1.1)
    result = ik.solve(path)
    assert result.ok.all() and result.extrapolated[-1] and not result.extrapolated[0]
    assert_legal_and_exact(ik, path, result.q)
    dq = np.abs(np.diff(result.q, axis=0)).max(axis=1)
    k = int(np.argmax(dq))
    fine = ik.solve(path[k] + np.linspace(0.0, 1.0, 11)[:, None] * (path[k + 1] - path[k]))
    assert np.abs(np.diff(fine.q, axis=0)).max() < 0.2 * dq[k]
    assert np.degrees(dq.max()) < 0.25  # per 0.1 in (inside the reached cells: < 0.06)


def test_the_same_target_gets_the_same_answer_and_closed_loops_do_not_drift(
    ik: TableIK,
) -> None:
    # A circle round a point of the hull's edge: half of it beyond, half inside.
    angle = np.linspace(0.0, 2.0 * np.pi, 400)
    circle = EDGE_POINT + 0.15 * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    loop = world(circle, -0.3)
    loops = np.concatenate([loop[:-1]] * 3 + [loop[-1:]])
    result = ik.solve(loops)
    assert result.ok.all() and 0 < result.extrapolated.sum() < len(loops)
    np.testing.assert_array_equal(result.q[-1], result.q[0])
    np.testing.assert_array_equal(result.q[: len(loop)], result.q[2 * (len(loop) - 1) :])
    for k in np.flatnonzero(result.extrapolated[: len(loop)])[::40]:
        single = ik.solve(loops[k].copy())
        np.testing.assert_array_equal(single.q, result.q[k])
        assert bool(single.extrapolated) and float(single.hull_distance_ft) > 0


def test_a_path_to_a_target_beyond_the_hull_reaches_it(ik: TableIK) -> None:
    start = ik.solve(world(np.array([23.0, 12.0]), 0.2)).q
    target = world(EDGE_POINT + 0.4 * EDGE_NORMAL, 0.3)
    path = plan_path(ik, start, target)
    assert path.reaches_target
    np.testing.assert_allclose(path.end_ft, target, atol=1e-9)
    assert path.max_error_ft < 1e-3 * INCH
    assert MODEL.is_legal(path.waypoints_q).all()


# ------------------------------------------------------------------ out of reach


def test_an_unreachable_targets_nearest_point_is_reachable_and_the_exhaustive_ones() -> None:
    # High by the mast, where the stage pitches (outward only) hold the arm off.
    targets = np.array([world(np.array([15.8, 24.0]), 0.5), world(np.array([15.3, 27.5]), -2.4)])
    ik = default_ik()
    result = ik.solve(targets)
    assert list(result.reason) == [OUT_OF_WORKSPACE] * 2
    np.testing.assert_allclose(MODEL.tcp(result.q), result.nearest_ft, atol=1e-6 * INCH)
    assert MODEL.is_legal(result.q).all()
    assert ik.solve(result.nearest_ft).ok.all()  # the point named is one the IK answers
    exhaustive = nearest_legal(MODEL, targets, starts=16, seed=0, stop_when_exact=False)
    assert not exhaustive.exact.any()
    ours = np.linalg.norm(result.nearest_ft - targets, axis=-1)
    assert (ours <= exhaustive.distance_ft + 0.1 * INCH).all()
    # Nearer than the hull of the reached cells, which was the answer before.
    assert (ours < result.hull_distance_ft - 0.25).all()


@pytest.mark.skipif(not core_kernels.AVAILABLE, reason="numba is off")
def test_beyond_the_hull_the_kernels_and_the_uncompiled_loop_agree(ik: TableIK) -> None:
    outside = np.array([EDGE_POINT + d * EDGE_NORMAL for d in (0.05, 0.2, 0.5)])
    targets = np.concatenate([world(outside, 1.0), [[0.0, -39.0, 14.0]]])  # last: beyond the wall
    fast = ik.solve(targets)
    slow = TableIK(MODEL, ik.table, use_kernels=False).solve(targets)
    np.testing.assert_array_equal(fast.reason, slow.reason)
    np.testing.assert_array_equal(fast.extrapolated, slow.extrapolated)
    np.testing.assert_allclose(fast.q[:3], slow.q[:3], atol=1e-9)
    # The nearest point of an unreachable target: the same within a hundredth of an inch
    # (the search's path is not bit-stable: many configurations reach one point).
    assert not fast.ok[3]
    np.testing.assert_allclose(fast.error_ft[3], slow.error_ft[3], atol=0.01 * INCH)
