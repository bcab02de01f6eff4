"""The exported URDF, read back by an outside tool (yourdfpy), is the same arm as `emma`."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from emma import ConfigurationError, default_model
from emma.arm.spec import CHAIN_POINT_NAMES, INDEPENDENT_JOINT_NAMES, JOINT_NAMES, LINK_NAMES
from emma.arm.urdf import FOOT_M, ROOT_LINK, to_urdf, write_urdf

MODEL = default_model()


def _load(path: Path) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(
        str(path), build_scene_graph=True, load_meshes=False, build_collision_scene_graph=False
    )


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> yourdfpy.URDF:
    return _load(write_urdf(MODEL, tmp_path_factory.mktemp("urdf") / "emma.urdf"))


def _frames(robot: yourdfpy.URDF, q11: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """`T_world_name` (len(names), 4, 4) in the file's units, by yourdfpy's FK.

    The chain is walked one named link to the next (each link's parent chain holds the
    previous name): yourdfpy's full-path query orders a 40-matrix product by dynamic
    programming, 3 ms a call, while the short hops are cheap and give the same product.
    """
    robot.update_cfg(np.asarray(q11, dtype=float))
    T = np.eye(4)
    previous = ROOT_LINK
    out = []
    for name in names:
        T = T @ robot.get_transform(frame_to=name, frame_from=previous)
        previous = name
        out.append(T)
    return np.array(out)


def test_urdf_loads_and_validates_in_yourdfpy(robot: yourdfpy.URDF) -> None:
    assert robot.validate()
    assert robot.base_link == ROOT_LINK


def test_urdf_has_the_20_joints_in_spec_order_with_their_limits(robot: yourdfpy.URDF) -> None:
    revolute = [j for j in robot.robot.joints if j.type == "revolute"]
    assert tuple(j.name for j in revolute) == JOINT_NAMES
    for joint, spec in zip(revolute, MODEL.arm.joints, strict=True):
        assert joint.limit.lower == spec.lower
        assert joint.limit.upper == spec.upper
        assert joint.limit.velocity == spec.velocity
    assert {j.type for j in robot.robot.joints} == {"revolute", "fixed"}


def test_urdf_mimic_joints_carry_the_stage_and_jaw_couplings(robot: yourdfpy.URDF) -> None:
    mimic = {j.name: j.mimic for j in robot.robot.joints if j.mimic is not None}
    expected = {
        **{
            f"s{s}c{c}_{a}": f"s{s}c1_{a}" for s in (4, 5) for c in (2, 3) for a in ("pitch", "yaw")
        },
        "jaw_right": "jaw_left",
    }
    assert {name: m.joint for name, m in mimic.items()} == expected
    assert all(m.multiplier == 1.0 and m.offset == 0.0 for m in mimic.values())
    # Outside tools see the 11 independent joints (the stage leaders stand for the stages).
    assert len(robot.actuated_joint_names) == len(INDEPENDENT_JOINT_NAMES)


def test_urdf_fk_matches_chain_points_at_200_random_configurations(
    robot: yourdfpy.URDF,
) -> None:
    rng = np.random.default_rng(20)
    q11 = rng.uniform(MODEL.independent_lower, MODEL.independent_upper, (200, 11))
    expected_ft = MODEL.chain_points(MODEL.expand(q11))
    for k in range(len(q11)):
        points_ft = _frames(robot, q11[k], CHAIN_POINT_NAMES)[:, :3, 3] / FOOT_M
        np.testing.assert_allclose(points_ft, expected_ft[k], rtol=0, atol=1e-6)


def test_urdf_capsule_links_have_the_frames_of_link_frames(robot: yourdfpy.URDF) -> None:
    rng = np.random.default_rng(21)
    for q11 in rng.uniform(MODEL.independent_lower, MODEL.independent_upper, (10, 11)):
        T_world_link = MODEL.link_frames(MODEL.expand(q11))
        # Each capsule link hangs off the chain point where it starts.
        points = _frames(robot, q11, CHAIN_POINT_NAMES)
        links = np.array(
            [
                points[k] @ robot.get_transform(name, CHAIN_POINT_NAMES[k])
                for k, name in enumerate(LINK_NAMES)
            ]
        )
        np.testing.assert_allclose(links[:, :3, :3], T_world_link[:, :3, :3], atol=1e-12)
        np.testing.assert_allclose(links[:, :3, 3] / FOOT_M, T_world_link[:, :3, 3], atol=1e-9)


def test_urdf_mast_mount_is_the_exact_half_turn_about_x(robot: yourdfpy.URDF) -> None:
    (mount,) = [j for j in robot.robot.joints if j.name == "mast_mount"]
    assert mount.type == "fixed"
    np.testing.assert_allclose(mount.origin, np.diag([1.0, -1.0, -1.0, 1.0]), rtol=0, atol=2e-16)
    text = to_urdf(MODEL)
    element = ET.fromstring(text).find("joint[@name='mast_mount']/origin")
    assert element is not None
    assert float(element.get("rpy", "").split()[0]) == math.pi


def test_urdf_collision_geometry_is_the_capsules(robot: yourdfpy.URDF) -> None:
    for k, name in enumerate(LINK_NAMES):
        link = robot.link_map[name]
        cylinders = [c.geometry.cylinder for c in link.collisions if c.geometry.cylinder]
        spheres = [c.geometry.sphere for c in link.collisions if c.geometry.sphere]
        assert len(cylinders) == 1 and len(spheres) == 2, name
        radius_m = MODEL.arm.link_radii_ft[k] * FOOT_M
        assert cylinders[0].radius == pytest.approx(radius_m, abs=1e-15)
        assert cylinders[0].length == pytest.approx(MODEL.arm.link_lengths_ft[k] * FOOT_M)
        assert all(s.radius == pytest.approx(radius_m, abs=1e-15) for s in spheres)
        assert link.visuals, f"{name} has no visual geometry"
    for jaw in ("jaw_left_finger", "jaw_right_finger"):
        link = robot.link_map[jaw]
        assert link.visuals[0].geometry.box is not None
        assert link.collisions[0].geometry.box is not None


def test_urdf_jaws_open_symmetrically_about_the_gripper_axis(robot: yourdfpy.URDF) -> None:
    q11 = np.zeros(11)
    q11[-1] = math.radians(30.0)
    robot.update_cfg(q11)
    left = robot.get_transform("jaw_left_finger", "gripper")
    right = robot.get_transform("jaw_right_finger", "gripper")
    mirror = np.diag([-1.0, 1.0, 1.0])
    np.testing.assert_allclose(mirror @ left[:3, 3], right[:3, 3], atol=1e-15)
    # Opening tilts each finger outward, away from the axis.
    assert left[0, 2] > 0 > right[0, 2]


def test_urdf_in_feet_matches_chain_points_unscaled(tmp_path: Path) -> None:
    robot = _load(write_urdf(MODEL, tmp_path / "emma_ft.urdf", units="ft"))
    rng = np.random.default_rng(22)
    for q11 in rng.uniform(MODEL.independent_lower, MODEL.independent_upper, (5, 11)):
        points_ft = _frames(robot, q11, CHAIN_POINT_NAMES)[:, :3, 3]
        np.testing.assert_allclose(points_ft, MODEL.chain_points(MODEL.expand(q11)), atol=1e-9)


def test_urdf_header_states_units_and_model_hash() -> None:
    assert "Lengths in metres (1 ft = 0.3048 m)" in to_urdf(MODEL)
    assert "Lengths in feet" in to_urdf(MODEL, units="ft")
    assert MODEL.hash in to_urdf(MODEL)


def test_urdf_unknown_units_raise_configuration_error() -> None:
    with pytest.raises(ConfigurationError, match="'m' or 'ft'"):
        to_urdf(MODEL, units="inch")  # type: ignore[arg-type]


def test_write_urdf_refuses_a_missing_folder_and_a_folder_path(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        write_urdf(MODEL, tmp_path / "missing" / "emma.urdf")
    with pytest.raises(IsADirectoryError, match="is a folder"):
        write_urdf(MODEL, tmp_path)
    (tmp_path / "plain").write_text("")
    with pytest.raises(NotADirectoryError, match="not a folder"):
        write_urdf(MODEL, tmp_path / "plain" / "emma.urdf")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain"]  # no temporary files left
