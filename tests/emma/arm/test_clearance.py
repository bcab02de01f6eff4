"""Clearance: hand-computed cases, and brute-force sampling of the capsules and surfaces.

The brute force knows only the geometry of SPEC section 4: it samples the tank's boundary
(the meridian profile: floor, wall, dome arc), the obstacles' surfaces and dense points on
each capsule's axis (a capsule is the union of balls of its radius centred on its axis),
and takes nearest distances with a k-d tree. Sampling can only overestimate a distance, so
each check is two-sided: exact <= brute force <= exact + the sampling tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.spatial import cKDTree

from emma import (
    JOINT_NAMES,
    ArmConfig,
    Box,
    ClearanceError,
    Cylinder,
    JointLimitError,
    JointSpec,
    Model,
    TankConfig,
    default_model,
)
from emma.arm.clearance import (
    DOME,
    FIRST_OBSTACLE,
    FLOOR,
    RISER,
    WALL,
    link_tank_clearances,
    pair_clearances,
    segment_object_distance,
    self_pairs,
)
from emma.arm.spec import LINK_NAMES

MODEL = default_model()
RADII = np.asarray(MODEL.arm.link_radii_ft)
# The default dome's sphere, by hand: through (r, z) = (37.5, 30) and (0, 39) with its centre
# on the axis at z_c: 37.5² + (30 - z_c)² = (39 - z_c)², so z_c = 30 - (37.5² - 9²) / 18.
DOME_CENTER_Z_FT = -43.625
DOME_RADIUS_FT = 82.625


def q_of(**degrees: float) -> np.ndarray:
    """A 20-vector from joint angles in degrees, the others 0 (coupling not implied)."""
    q = np.zeros(20)
    for name, value in degrees.items():
        q[JOINT_NAMES.index(name)] = math.radians(value)
    return q


def _random_q(n: int, seed: int, spread: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    middle, half = (MODEL.upper + MODEL.lower) / 2, (MODEL.upper - MODEL.lower) / 2
    return rng.uniform(middle - spread * half, middle + spread * half, (n, 20))


def _axis_samples(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """n points on the segment [a, b], both ends included: (n, 3)."""
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


# ------------------------------------------------------------------ brute force: tank


class TankBruteForce:
    """Signed distance to the tank boundary by its nearest sample (positive inside).

    The tank is a solid of revolution, so a point's nearest boundary point lies in the
    point's own meridian half-plane: a 2-D search over the boundary's profile (floor, wall,
    dome arc), parametrised by arc length u. Every sample is compared on a coarse grid of u,
    then on a fine one around the best coarse sample. (A k-d tree is slow here: the profile
    is a curve round the queries, and its boxes overlap their balls.)
    """

    def __init__(self, tank: TankConfig, coarse_ft: float = 0.1, fine_ft: float = 1e-3) -> None:
        self.tank = tank
        R, H = tank.radius_ft, tank.wall_height_ft
        self.start = math.atan2(H - tank.dome_center_z_ft, R)  # the dome arc's first angle
        self.ends = np.cumsum([R, H, tank.dome_radius_ft * (math.pi / 2 - self.start)])
        self.coarse_ft, self.fine_ft = coarse_ft, fine_ft
        # Near the boundary the fine grid decides (error <= fine / 2); farther than 1 ft, a
        # coarse sample is within coarse² / (8 · 1 ft) of the distance.
        self.tolerance_ft = max(fine_ft / 2, coarse_ft**2 / 8) + 1e-6
        self.coarse_u = np.linspace(0.0, self.ends[-1], int(self.ends[-1] / coarse_ft) + 1)
        self.coarse_rz, _ = self.profile(self.coarse_u)

    def profile(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Boundary points (..., 2) of (r, z) at arc lengths u, and their surface (...)."""
        tank = self.tank
        u = np.clip(u, 0.0, self.ends[-1])
        angle = self.start + (u - self.ends[1]) / tank.dome_radius_ft
        floor = np.stack([u, np.zeros_like(u)], -1)
        wall = np.stack([np.full_like(u, tank.radius_ft), u - self.ends[0]], -1)
        dome = np.stack(
            [
                tank.dome_radius_ft * np.cos(angle),
                tank.dome_center_z_ft + tank.dome_radius_ft * np.sin(angle),
            ],
            -1,
        )
        surface = np.where(u <= self.ends[0], FLOOR, np.where(u <= self.ends[1], WALL, DOME))
        points = np.where(
            (surface == FLOOR)[..., None], floor, np.where((surface == WALL)[..., None], wall, dome)
        )
        return points, surface

    def inside(self, points: np.ndarray) -> np.ndarray:
        r = np.hypot(points[..., 0], points[..., 1])
        to_center = np.hypot(r, points[..., 2] - self.tank.dome_center_z_ft)
        return (
            (points[..., 2] >= 0)
            & (r <= self.tank.radius_ft)
            & (to_center <= self.tank.dome_radius_ft)
        )

    def distance(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (M,) of points (M, 3), and the surface of the nearest sample (M,)."""
        r = np.hypot(points[:, 0], points[:, 1])
        query = np.stack([r, points[:, 2]], -1)
        coarse = np.linalg.norm(query[:, None, :] - self.coarse_rz[None, :, :], axis=-1)
        best_u = self.coarse_u[np.argmin(coarse, axis=1)]
        window = 2 * self.coarse_ft
        u = best_u[:, None] + np.linspace(-window, window, int(2 * window / self.fine_ft) + 1)
        fine_rz, fine_surface = self.profile(u)
        fine = np.linalg.norm(query[:, None, :] - fine_rz, axis=-1)
        nearest = np.argmin(fine, axis=1)
        d = np.minimum(fine[np.arange(len(r)), nearest], coarse.min(axis=1))
        surface = fine_surface[np.arange(len(r)), nearest]
        surface = np.where((surface == DOME) & (r < self.tank.riser_radius_ft), RISER, surface)
        return np.where(self.inside(points), d, -d), surface


@pytest.fixture(scope="module")
def tank_brute() -> TankBruteForce:
    return TankBruteForce(MODEL.tank)


# ------------------------------------------------------------------ brute force: self


def _brute_segment_distances(
    a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray
) -> np.ndarray:
    """Smallest distance between sampled points of segment pairs [a0, a1], [b0, b1] (P, 3):
    a grid over the two segment parameters, then a fine grid around its best cell. (P,)"""

    def grid(s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = a0[:, None] + s[..., None] * (a1 - a0)[:, None]  # (P, n, 3)
        q = b0[:, None] + t[..., None] * (b1 - b0)[:, None]
        d = np.linalg.norm(p[:, :, None] - q[:, None, :], axis=-1).reshape(len(a0), -1)
        best = np.argmin(d, axis=1)
        i, j = np.unravel_index(best, (s.shape[-1], t.shape[-1]))
        return d[np.arange(len(a0)), best], i, j

    n = 81
    coarse = np.broadcast_to(np.linspace(0.0, 1.0, n), (len(a0), n))
    best, i, j = grid(coarse, coarse)
    window = 2.0 / (n - 1)
    fine = np.linspace(-window, window, 121)
    s = np.clip(coarse[0, i][:, None] + fine, 0.0, 1.0)
    t = np.clip(coarse[0, j][:, None] + fine, 0.0, 1.0)
    return np.minimum(best, grid(s, t)[0])


# ------------------------------------------------------------------ brute force: obstacles


def _object_frame(obstacle: Box | Cylinder) -> tuple[np.ndarray, np.ndarray]:
    """Origin and rotation (columns: the object's own axes) of an object's frame; a
    cylinder's own z is its axis, from its start."""
    if isinstance(obstacle, Box):
        yaw = math.radians(obstacle.yaw_deg)
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array(obstacle.center_ft), np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    a, b = np.array(obstacle.start_ft), np.array(obstacle.end_ft)
    w = (b - a) / np.linalg.norm(b - a)
    helper = np.array([1.0, 0, 0]) if abs(w[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(w, helper)
    u /= np.linalg.norm(u)
    return a, np.column_stack([u, np.cross(w, u), w])


def _obstacle_surface(obstacle: Box | Cylinder, spacing_ft: float) -> np.ndarray:
    """Points on the surface of an object, about `spacing_ft` apart: (S, 3)."""

    def span(lo: float, hi: float) -> np.ndarray:
        return np.linspace(lo, hi, max(int((hi - lo) / spacing_ft), 2) + 1)

    origin, rotation = _object_frame(obstacle)
    if isinstance(obstacle, Box):
        hi = np.array(obstacle.size_ft) / 2
        lo = -hi
        faces = []
        for axis in range(3):
            u, v = [k for k in range(3) if k != axis]
            U, V = np.meshgrid(span(lo[u], hi[u]), span(lo[v], hi[v]), indexing="ij")
            for level in (lo[axis], hi[axis]):
                face = np.empty((U.size, 3))
                face[:, axis], face[:, u], face[:, v] = level, U.ravel(), V.ravel()
                faces.append(face)
        local = np.concatenate(faces)
    else:
        r, h = obstacle.radius_ft, obstacle.length_ft
        angles = span(0.0, 2 * math.pi * r)[:-1] / r
        A, Z = np.meshgrid(angles, span(0.0, h), indexing="ij")
        side = np.stack([r * np.cos(A.ravel()), r * np.sin(A.ravel()), Z.ravel()], 1)
        caps = []
        for radius in span(0.0, r):
            around = np.linspace(
                0, 2 * math.pi, max(int(2 * math.pi * radius / spacing_ft), 1), endpoint=False
            )
            ring = np.stack([radius * np.cos(around), radius * np.sin(around)], 1)
            for z in (0.0, h):
                caps.append(np.column_stack([ring, np.full(len(ring), z)]))
        local = np.concatenate([side, *caps])
    return origin + local @ rotation.T


def _inside_obstacle(obstacle: Box | Cylinder, p: np.ndarray) -> np.ndarray:
    origin, rotation = _object_frame(obstacle)
    local = (p - origin) @ rotation
    if isinstance(obstacle, Box):
        return np.all(np.abs(local) <= np.array(obstacle.size_ft) / 2, axis=-1)
    radial = np.hypot(local[..., 0], local[..., 1])
    return (
        (radial <= obstacle.radius_ft)
        & (local[..., 2] >= 0)
        & (local[..., 2] <= obstacle.length_ft)
    )


def _floor_box(name: str, x: float, y: float, sx: float, sy: float, h: float) -> Box:
    """A box of sizes sx, sy, h standing on the floor at (x, y)."""
    return Box(name, (x, y, h / 2), (sx, sy, h))


def _floor_cylinder(name: str, x: float, y: float, r: float, h: float) -> Cylinder:
    """A vertical cylinder of radius r from the floor up to h at (x, y)."""
    return Cylinder(name, (x, y, 0.0), (x, y, h), r)


# ------------------------------------------------------------------ hand-computed cases


def test_arm_hanging_straight_down_penetrates_the_floor_by_the_gripper_tip() -> None:
    # All angles 0: the TCP is at z = 42 - 13 - 33 - 7.5 - 4.5 - 1 - 1 = -18 ft.
    c = MODEL.clearance(np.zeros(20))
    assert float(c.tank_ft) == pytest.approx(-18.0 - 0.2, abs=1e-12)
    assert (int(c.tank_link), int(c.tank_surface)) == (LINK_NAMES.index("gripper"), FLOOR)
    # Straight, the nearest non-adjacent pair is stage-5 segment 3 and the gripper, the 1-ft
    # wrist between them: 1 - 0.3 - 0.2 = 0.5 ft.
    assert float(c.self_ft) == pytest.approx(0.5, abs=1e-12)
    assert tuple(c.self_pair) == (LINK_NAMES.index("stage5_seg3"), LINK_NAMES.index("gripper"))


@pytest.mark.parametrize("gap_ft", [0.0, 0.2, -0.3])
def test_curled_arm_touching_its_own_mast(gap_ft: float) -> None:
    """Stage 1 at alpha, stages 2 and 3 at 90°: stage 3 ends at 11 (cos a, sin a) from the
    mast's end, heading down; the first stage-4 coupling turns it level, back towards the
    mast, so stage 4 ends 11 cos(a) - 7.5 ft from the mast's axis, at height 29 + 11 sin(a)
    (within the mast's 29..42 ft). Choose a so that this is 0.85 + gap: the capsules of the
    mast (0.5) and stage-4 segment 3 (0.35) are `gap` apart. Stage 5 then hangs straight
    down beside the mast, farther off by its smaller radius (0.3): clearance gap + 0.05.
    (The joint limits keep the real arm from curling this far; clearance is geometry.)"""
    alpha = math.degrees(math.acos((7.5 + 0.85 + gap_ft) / 11.0))
    q = q_of(
        stage1_pitch=alpha, stage2_pitch=90, stage3_pitch=90, s4c1_pitch=90 - alpha, s5c1_pitch=90
    )
    c = MODEL.clearance(q)
    assert float(c.self_ft) == pytest.approx(gap_ft, abs=1e-12)
    assert tuple(c.self_pair) == (LINK_NAMES.index("mast"), LINK_NAMES.index("stage4_seg3"))
    pairs = dict(
        zip(
            map(tuple, self_pairs().tolist()),
            pair_clearances(MODEL, MODEL.chain_points(q)),
            strict=True,
        )
    )
    assert pairs[(0, LINK_NAMES.index("stage5_seg1"))] == pytest.approx(gap_ft + 0.05, abs=1e-12)
    assert float(c.tank_ft) > 0.25  # it is all well inside the tank


@pytest.mark.parametrize("mast_deg", [0.0, 57.0, -140.0])
def test_level_arm_reaches_through_the_wall_by_the_right_depth(mast_deg: float) -> None:
    # Stages 1 and 2 at 45°: stage 1 slants 11 sin 45° out, everything after it is level at
    # z = 29 - 11 cos 45°, so the TCP is at radius 11 sin 45° + 11 + 11 + 14 from the axis,
    # whichever way the mast turns.
    q = q_of(mast_roll=mast_deg, stage1_pitch=45, stage2_pitch=45)
    tcp_radius = 11 * math.sqrt(0.5) + 36.0
    c = MODEL.clearance(q)
    assert float(c.tank_ft) == pytest.approx(37.5 - tcp_radius - 0.2, abs=1e-12)
    assert (int(c.tank_link), int(c.tank_surface)) == (LINK_NAMES.index("gripper"), WALL)
    # A wider tank (same wall and dome heights): the TCP stops short of the wall.
    wide = Model(tank=TankConfig(radius_ft=45.0)).clearance(q)
    assert float(wide.tank_ft) == pytest.approx(45.0 - tcp_radius - 0.2, abs=1e-12)
    assert (int(wide.tank_link), int(wide.tank_surface)) == (LINK_NAMES.index("gripper"), WALL)


@pytest.mark.parametrize("mast_deg", [0.0, 100.0])
def test_arm_pointing_up_and_out_pierces_the_dome_by_the_right_depth(mast_deg: float) -> None:
    # Stages at 45°, 90°, 135° from the vertical, then 14 ft more at 135°: the TCP is at
    # r = 11 + 36 sin 45°, z = 29 + 14 cos 45°; the dome's sphere is (0, z_c) radius R_d.
    q = q_of(mast_roll=mast_deg, stage1_pitch=45, stage2_pitch=45, stage3_pitch=45)
    r, z = 11 + 36 * math.sqrt(0.5), 29 + 14 * math.sqrt(0.5)
    c = MODEL.clearance(q)
    expected = DOME_RADIUS_FT - math.hypot(r, z - DOME_CENTER_Z_FT) - 0.2
    assert float(c.tank_ft) == pytest.approx(expected, abs=1e-12)
    assert (int(c.tank_link), int(c.tank_surface)) == (LINK_NAMES.index("gripper"), DOME)


def test_link_folded_up_into_the_riser_is_reported_at_the_riser() -> None:
    # Stage 1 straight up (z 29 -> 40, on the axis), stage 2 straight back down: their joint
    # is 1 ft above the dome apex (39 ft), inside the riser's opening; radius 0.5.
    c = MODEL.clearance(q_of(stage1_pitch=180, stage2_pitch=180))
    assert float(c.tank_ft) == pytest.approx(-1.0 - 0.5, abs=1e-12)
    assert int(c.tank_surface) == RISER
    assert int(c.tank_link) in (1, 2)  # both end there with the same radius


def test_the_mast_is_not_checked_against_the_tank() -> None:
    tank, _ = link_tank_clearances(MODEL, MODEL.chain_points(np.zeros(20)))
    assert tank[0] == math.inf and np.isfinite(tank[1:]).all()


def _short_arm_model(*obstacles: Box | Cylinder) -> Model:
    # Stages of 4 ft: hanging straight, the TCP is at z = 42 - 13 - 12 - 14 = 3 ft.
    return Model(
        arm=ArmConfig(stage_lengths_ft=(4.0, 4.0, 4.0)), tank=TankConfig(obstacles=obstacles)
    )


def test_box_below_the_hanging_arm_is_the_nearest_surface() -> None:
    # Box x 0.5..2.5, top 1 ft: its nearest point to the TCP (0, 0, 3) is the edge (0.5, 0, 1).
    model = _short_arm_model(_floor_box("crate", 1.5, 0.0, 2.0, 2.0, 1.0))
    c = model.clearance(np.zeros(20))
    assert float(c.tank_ft) == pytest.approx(math.hypot(0.5, 2.0) - 0.2, abs=1e-9)
    assert (int(c.tank_link), int(c.tank_surface)) == (LINK_NAMES.index("gripper"), FIRST_OBSTACLE)
    assert "gripper to crate (box)" in c.describe(model.tank)


def test_cylinder_under_the_arm_beats_the_floor_and_a_farther_box() -> None:
    model = _short_arm_model(
        _floor_box("far", 10.0, 10.0, 1.0, 1.0, 1.0), _floor_cylinder("post", 0.2, 0.0, 1.0, 2.0)
    )
    c = model.clearance(np.zeros(20))
    assert float(c.tank_ft) == pytest.approx(3.0 - 2.0 - 0.2, abs=1e-9)  # TCP to the flat top
    assert int(c.tank_surface) == FIRST_OBSTACLE + 1
    without = _short_arm_model().clearance(np.zeros(20))
    assert float(without.tank_ft) == pytest.approx(3.0 - 0.2, abs=1e-12)
    assert int(without.tank_surface) == FLOOR


def test_arm_through_an_obstacle_has_negative_clearance() -> None:
    model = _short_arm_model(_floor_cylinder("post", 0.0, 0.0, 1.0, 5.0))  # top at z = 5 ft
    c = model.clearance(np.zeros(20))
    # The wrist (z 5 -> 4) ends 1 ft under the top and 1 ft from the side: 1 ft deep, and of
    # radius 0.25; the gripper (z 4 -> 3), as deep, is thinner (0.2).
    assert float(c.tank_ft) == pytest.approx(-1.0 - 0.25, abs=1e-9)
    assert (int(c.tank_link), int(c.tank_surface)) == (LINK_NAMES.index("wrist"), FIRST_OBSTACLE)


# ------------------------------------------------------------------ brute force


def test_tank_clearance_matches_brute_force_sampling(tank_brute: TankBruteForce) -> None:
    q = _random_q(40, seed=3)
    points = MODEL.chain_points(q)
    per_link, per_surface = link_tank_clearances(MODEL, points)
    c = MODEL.clearance(q)
    tol = tank_brute.tolerance_ft
    compared = indexed = 0
    for n in range(len(q)):
        # 21 points on the axis of each link after the mast: (11, 21, 3).
        samples = points[n, 1:-1, None] + np.linspace(0, 1, 21)[:, None] * (
            points[n, 2:, None] - points[n, 1:-1, None]
        )
        d, s = tank_brute.distance(samples.reshape(-1, 3))
        d, s = d.reshape(11, 21), s.reshape(11, 21)
        best = np.argmin(d, axis=1)
        brute = np.concatenate([[np.inf], d[np.arange(11), best] - RADII[1:]])
        surface = np.concatenate([[-1], s[np.arange(11), best]])
        inside = np.concatenate([[True], tank_brute.inside(samples).all(axis=1)])
        for k in range(1, 12):
            if inside[k]:
                assert per_link[n, k] - 1e-12 <= brute[k] <= per_link[n, k] + tol, (n, k)
                compared += 1
            else:  # a penetration is reported as one: the capsule's axis leaves the tank
                assert per_link[n, k] <= -RADII[k] + 1e-12, (n, k)
        if inside[1:].all():
            order = np.argsort(brute)
            assert float(c.tank_ft[n]) == pytest.approx(brute[order[0]], abs=tol)
            if brute[order[1]] - brute[order[0]] > 2 * tol:
                assert int(c.tank_link[n]) == order[0]
                assert int(c.tank_surface[n]) == surface[order[0]] == per_surface[n, order[0]]
                indexed += 1
    assert compared > 130 and indexed > 5  # the sample exercised the comparison


@pytest.mark.parametrize("spread", [1.0, 2.5])
def test_self_clearance_matches_brute_force_sampling(spread: float) -> None:
    # spread 2.5: angles far past the limits, so links come close, touch and cross.
    q = _random_q(12, seed=4, spread=spread)
    points = MODEL.chain_points(q)
    exact = pair_clearances(MODEL, points)
    c = MODEL.clearance(q)
    pairs = self_pairs()
    for n in range(len(q)):
        i, j = pairs[:, 0], pairs[:, 1]
        brute = _brute_segment_distances(
            points[n, i], points[n, i + 1], points[n, j], points[n, j + 1]
        )
        brute = brute - RADII[i] - RADII[j]
        assert np.all(exact[n] - 1e-12 <= brute) and np.all(brute <= exact[n] + 2e-3), n
        best = int(np.argmin(brute))
        assert float(c.self_ft[n]) == pytest.approx(brute[best], abs=2e-3)
        if np.partition(brute, 1)[1] - brute[best] > 4e-3:
            assert tuple(c.self_pair[n]) == tuple(pairs[best])


@pytest.mark.parametrize(
    "make",
    [
        lambda x, y, rng: _floor_box("b", x, y, *rng.uniform(0.5, 1.5, 2), rng.uniform(0.5, 2)),
        lambda x, y, rng: _floor_cylinder("c", x, y, rng.uniform(0.3, 1.0), rng.uniform(0.5, 2)),
        # A box turned about z and lifted off the floor; a slanted pipe through the TCP's area.
        lambda x, y, rng: Box(
            "turned", (x, y, rng.uniform(1, 3)), rng.uniform(0.5, 2.0, 3), rng.uniform(-180, 180)
        ),
        lambda x, y, rng: Cylinder(
            "slanted",
            (x - 4, y + rng.uniform(-2, 2), rng.uniform(0.5, 4)),
            (x + 4, y + rng.uniform(-2, 2), rng.uniform(0.5, 4)),
            rng.uniform(0.3, 1.0),
        ),
    ],
    ids=["box", "cylinder", "turned-box", "slanted-cylinder"],
)
def test_obstacle_distance_matches_brute_force_sampling(
    make: Callable[[float, float, np.random.Generator], Box | Cylinder],
) -> None:
    rng = np.random.default_rng(5)
    q = _random_q(200, seed=6)
    points = MODEL.chain_points(q)
    points = points[points[:, -1, 2] > 0.5][:4]  # TCP above the floor, where obstacles stand
    coarse_ft, fine_ft, near_ft = 0.1, 0.005, 1.5
    for n in range(len(points)):
        tcp = points[n, -1]
        obstacle = make(tcp[0] + rng.uniform(-1.0, 1.0), tcp[1] + rng.uniform(-1.0, 1.0), rng)
        coarse = _obstacle_surface(obstacle, coarse_ft)
        # Only near queries go to the fine k-d tree: a far one would visit most of it.
        fine = cKDTree(_obstacle_surface(obstacle, fine_ft))
        exact = segment_object_distance(obstacle, points[n, :-1], points[n, 1:])
        for k in range(12):
            samples = _axis_samples(points[n, k], points[n, k + 1], 201)
            d = np.linalg.norm(samples[:, None] - coarse[None], axis=-1).min(axis=1)
            near, _ = fine.query(samples, distance_upper_bound=near_ft)
            d = np.where(np.isfinite(near), near, d)
            inside = _inside_obstacle(obstacle, samples)
            brute = float(np.min(np.where(inside, -d, d)))
            # Sampled, a distance out is too long and a depth in too deep: by the fine
            # spacing near the surface; beyond, by coarse² / (8 · the smallest radius of
            # curvature, 0.3 ft), the error of a coarse sample on a curved side.
            assert abs(brute - exact[k]) <= fine_ft, (n, k, obstacle)
            if not inside.any():
                assert exact[k] - 1e-9 <= brute, (n, k, obstacle)


# ------------------------------------------------------------------ legality


def _legal_q() -> np.ndarray:
    # Stages 1-2 at 45° (level at z = 21.2 ft), stage 4 curling down: TCP near r = 33 ft.
    return q_of(stage1_pitch=45, stage2_pitch=45, s4c1_pitch=-25, s4c2_pitch=-25, s4c3_pitch=-25)


def test_is_legal_accepts_a_configuration_clear_of_everything() -> None:
    q = _legal_q()
    assert bool(MODEL.is_legal(q))
    MODEL.require_legal(q)
    c = MODEL.clearance(q)
    assert float(c.tank_ft) >= 0.25 and float(c.self_ft) >= 0.1


def test_is_legal_is_vectorised_with_the_batch_shape() -> None:
    q = np.stack([_legal_q(), np.zeros(20), _legal_q()]).reshape(3, 1, 20)
    legal = MODEL.is_legal(q)
    assert legal.shape == (3, 1) and legal.dtype == bool
    np.testing.assert_array_equal(legal[:, 0], [True, False, True])


def test_is_legal_checks_the_joint_limits_too() -> None:
    q = _legal_q()
    q[16] = math.radians(181.0)  # wrist roll past its limit: the geometry is still clear
    assert float(MODEL.clearance(q).tank_ft) > 0.25
    assert not bool(MODEL.is_legal(q))
    with pytest.raises(JointLimitError, match=r"wrist_roll is at 181\.0000 deg"):
        MODEL.require_legal(q)


def test_require_legal_says_which_link_touches_what() -> None:
    q = np.stack([_legal_q(), np.zeros(20)])
    with pytest.raises(ClearanceError) as error:
        MODEL.require_legal(q)
    message = str(error.value)
    assert message.startswith("configuration 1 is not legal: tank clearance -18.200 ft")
    assert "(gripper to floor)" in message and "at least 0.25 ft from the tank" in message


def test_require_legal_reports_a_self_collision_by_its_pair() -> None:
    # Limits wide enough for the curled arm of the mast case, 0.05 ft from the mast.
    wide = tuple(
        JointSpec(j.name, -math.pi, math.pi, j.velocity, j.acceleration) for j in MODEL.arm.joints
    )
    model = Model(arm=ArmConfig(joints=wide))
    alpha = math.degrees(math.acos((7.5 + 0.85 + 0.05) / 11.0))
    q = q_of(
        stage1_pitch=alpha, stage2_pitch=90, stage3_pitch=90, s4c1_pitch=90 - alpha, s5c1_pitch=90
    )
    assert not bool(model.is_legal(q))
    with pytest.raises(ClearanceError, match=r"self clearance 0\.050 ft \(mast to stage4_seg3\)"):
        model.require_legal(q)
