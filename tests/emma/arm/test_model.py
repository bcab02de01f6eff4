"""The model: SPEC defaults, the hash, the coupling (expand / reduce), immutability, checks."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from emma import (
    INDEPENDENT_JOINT_NAMES,
    JOINT_NAMES,
    ArmConfig,
    Box,
    ConfigurationError,
    CouplingError,
    Cylinder,
    JointLimitError,
    JointSpec,
    Model,
    NonFiniteError,
    ShapeError,
    TankConfig,
    WasteSurface,
    default_model,
)
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT, INDEPENDENT_OF_JOINT

MODEL = default_model()

# SPEC section 3, as written there: name -> (lower, upper, v max, a max) in degrees.
SPEC_JOINTS_DEG = {
    "mast_roll": (-180, 180, 10, 20),
    **{f"stage{k}_pitch": (0, 45, 4, 8) for k in (1, 2, 3)},
    **{f"s4c{c}_pitch": (-30, 30, 8, 16) for c in (1, 2, 3)},
    **{f"s4c{c}_yaw": (-15, 15, 8, 16) for c in (1, 2, 3)},
    **{f"s5c{c}_{a}": (-30, 30, 10, 20) for c in (1, 2, 3) for a in ("pitch", "yaw")},
    "wrist_roll": (-180, 180, 30, 60),
    "wrist_pitch": (-60, 60, 20, 40),
    "jaw_left": (0, 30, 30, 60),
    "jaw_right": (0, 30, 30, 60),
}

independent11 = arrays(np.float64, (11,), elements=st.floats(-10.0, 10.0))


# ------------------------------------------------------------------ defaults


def test_joint_names_are_the_spec_order() -> None:
    assert len(JOINT_NAMES) == 20
    assert set(JOINT_NAMES) == set(SPEC_JOINTS_DEG)
    assert JOINT_NAMES[4:10] == tuple(f"s4c{c}_{a}" for c in (1, 2, 3) for a in ("pitch", "yaw"))
    assert INDEPENDENT_JOINT_NAMES == (
        "mast_roll", "stage1_pitch", "stage2_pitch", "stage3_pitch", "stage4_pitch",
        "stage4_yaw", "stage5_pitch", "stage5_yaw", "wrist_roll", "wrist_pitch", "gripper",
    )  # fmt: skip


def test_default_limits_equal_the_spec_table() -> None:
    for j, name in enumerate(JOINT_NAMES):
        lower, upper, v, a = (math.radians(x) for x in SPEC_JOINTS_DEG[name])
        assert MODEL.arm.joints[j].name == name
        assert (MODEL.lower[j], MODEL.upper[j]) == pytest.approx((lower, upper), abs=1e-15), name
        assert MODEL.velocity_limits[j] == pytest.approx(v, abs=1e-15), name
        assert MODEL.acceleration_limits[j] == pytest.approx(a, abs=1e-15), name


def test_independent_limits_are_those_of_the_joints_they_drive() -> None:
    for i, first in enumerate(FIRST_JOINT_OF_INDEPENDENT):
        assert MODEL.independent_lower[i] == MODEL.lower[first]
        assert MODEL.independent_upper[i] == MODEL.upper[first]
        assert MODEL.independent_velocity_limits[i] == MODEL.velocity_limits[first]
        assert MODEL.independent_acceleration_limits[i] == MODEL.acceleration_limits[first]
    assert np.degrees(MODEL.independent_upper[4:8]).tolist() == pytest.approx([30, 15, 30, 30])


def test_default_geometry_equals_the_spec() -> None:
    arm = MODEL.arm
    assert arm.z_top_ft == 42.0
    assert arm.link_lengths_ft == (13, 11, 11, 11, 2.5, 2.5, 2.5, 1.5, 1.5, 1.5, 1.0, 1.0)
    assert arm.link_radii_ft == (0.5, 0.5, 0.5, 0.5, 0.35, 0.35, 0.35, 0.3, 0.3, 0.3, 0.25, 0.2)
    assert (arm.tank_clearance_ft, arm.self_clearance_ft) == (0.25, 0.1)


def test_default_tank_equals_the_spec() -> None:
    tank = MODEL.tank
    assert (tank.radius_ft, tank.wall_height_ft, tank.dome_apex_ft) == (37.5, 30.0, 39.0)
    assert (tank.riser_radius_ft, tank.riser_top_ft, tank.obstacles) == (1.0, 42.0, ())
    # The dome's sphere passes through the wall top (r = 37.5, z = 30) and the apex.
    assert tank.dome_center_z_ft == pytest.approx(30 - (37.5**2 - 9**2) / 18)
    assert math.hypot(37.5, 30 - tank.dome_center_z_ft) == pytest.approx(tank.dome_radius_ft)


# ------------------------------------------------------------------ hash


def test_hash_is_a_sha256_shared_by_equal_models() -> None:
    assert len(MODEL.hash) == 64 and int(MODEL.hash, 16) >= 0
    assert Model().hash == MODEL.hash
    assert Model(arm=ArmConfig(), tank=TankConfig()) == MODEL


def test_hash_is_the_same_in_another_process() -> None:
    code = "from emma import default_model; print(default_model().hash)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == MODEL.hash


def _changed(value: object) -> object:
    """A different value of the same kind, for every field type of the configuration."""
    if isinstance(value, float):
        return value + 0.5
    if isinstance(value, tuple) and value and isinstance(value[0], float):
        return (value[0] * 1.01, *value[1:])
    if isinstance(value, tuple) and value and isinstance(value[0], JointSpec):
        return (dataclasses.replace(value[0], velocity=value[0].velocity * 2), *value[1:])
    if value == ():
        return (Box("crate", (10.0, 0.0, 1.5), (2.0, 2.0, 3.0)),)
    if value is None:  # the waste surface
        return WasteSurface((-38.0, -38.0), 38.0, np.full((3, 3), 1.0))
    raise AssertionError(f"no change defined for {value!r}")


@pytest.mark.parametrize(
    ("part", "name"),
    [("arm", f.name) for f in dataclasses.fields(ArmConfig)]
    + [("tank", f.name) for f in dataclasses.fields(TankConfig)],
)
def test_hash_changes_when_any_field_changes(part: str, name: str) -> None:
    config = getattr(MODEL, part)
    changed = dataclasses.replace(config, **{name: _changed(getattr(config, name))})
    assert Model(**{part: changed}).hash != MODEL.hash


def test_hash_tells_obstacles_apart() -> None:
    box = Model(tank=TankConfig(obstacles=(Box("a", (10.0, 0.0, 1.5), (2.0, 2.0, 3.0)),)))
    cylinder = Model(tank=TankConfig(obstacles=(Cylinder("a", (10.0, 0, 0), (10.0, 0, 3), 2.0),)))
    moved = Model(tank=TankConfig(obstacles=(Box("a", (10.0, 1e-12, 1.5), (2.0, 2.0, 3.0)),)))
    renamed = Model(tank=TankConfig(obstacles=(Box("b", (10.0, 0.0, 1.5), (2.0, 2.0, 3.0)),)))
    hashes = {MODEL.hash, box.hash, cylinder.hash, moved.hash, renamed.hash}
    assert len(hashes) == 5


def test_to_dict_holds_arm_and_tank_in_plain_data() -> None:
    data = MODEL.to_dict()
    assert set(data) == {"arm", "tank"}
    assert data["arm"]["joints"][0]["name"] == "mast_roll"  # type: ignore[index]


# ------------------------------------------------------------------ coupling


@settings(max_examples=100, deadline=None)
@given(q11=independent11)
def test_expand_then_reduce_gives_back_the_independent_joints(q11: np.ndarray) -> None:
    q = MODEL.expand(q11)
    assert q.shape == (20,)
    np.testing.assert_array_equal(MODEL.reduce(q), q11)
    np.testing.assert_array_equal(q, MODEL.coupling_matrix @ q11)
    np.testing.assert_array_equal(q, q11[list(INDEPENDENT_OF_JOINT)])


@settings(max_examples=100, deadline=None)
@given(q11=independent11)
def test_reduce_then_expand_gives_back_a_coupled_configuration(q11: np.ndarray) -> None:
    q = MODEL.expand(q11)
    np.testing.assert_array_equal(MODEL.expand(MODEL.reduce(q)), q)


def test_expand_of_the_10_positioning_joints_closes_the_gripper() -> None:
    q = MODEL.expand(np.ones((4, 10)))
    assert q.shape == (4, 20)
    np.testing.assert_array_equal(q[:, 18:], 0.0)
    np.testing.assert_array_equal(q[:, :18], 1.0)


@pytest.mark.parametrize(
    "j", [j for j in range(20) if FIRST_JOINT_OF_INDEPENDENT[INDEPENDENT_OF_JOINT[j]] != j]
)
def test_reduce_refuses_a_broken_coupling_naming_both_joints(j: int) -> None:
    q = np.zeros((3, 20))
    q[2, j] = 1e-6
    lead = JOINT_NAMES[FIRST_JOINT_OF_INDEPENDENT[INDEPENDENT_OF_JOINT[j]]]
    with pytest.raises(
        CouplingError, match=f"{JOINT_NAMES[j]} differs from its coupled joint {lead}"
    ):
        MODEL.reduce(q)
    q[2, j] = 1e-10  # within the tolerance
    assert MODEL.reduce(q).shape == (3, 11)


def test_expand_and_reduce_check_shapes_and_finiteness() -> None:
    with pytest.raises(ShapeError, match=r"q11 must have shape \(\.\.\., 11\) or \(\.\.\., 10\)"):
        MODEL.expand(np.zeros(12))
    with pytest.raises(ShapeError, match=r"\(\.\.\., 20\)"):
        MODEL.reduce(np.zeros(11))
    with pytest.raises(NonFiniteError):
        MODEL.expand(np.full(11, math.nan))


def test_within_limits_and_require_within_limits_name_the_joint() -> None:
    q = np.zeros(20)
    assert MODEL.within_limits(q)
    q[17] = math.radians(61.0)
    assert not MODEL.within_limits(q)
    with pytest.raises(JointLimitError, match=r"wrist_pitch is at 61\.0000 deg; allowed -60\.0000"):
        MODEL.require_within_limits(q)
    np.testing.assert_array_equal(MODEL.within_limits(np.stack([np.zeros(20), q])), [True, False])


# ------------------------------------------------------------------ immutability


@pytest.mark.parametrize(
    ("value", "field"),
    [
        (MODEL, "arm"),
        (MODEL.arm, "z_top_ft"),
        (MODEL.tank, "radius_ft"),
        (MODEL.arm.joints[0], "upper"),
        (Box("b", (1.0, 1.0, 1.0), (1.0, 1.0, 1.0)), "yaw_deg"),
        (Cylinder("c", (1.0, 1.0, 0.0), (1.0, 1.0, 1.0), 1.0), "radius_ft"),
    ],
)
def test_configuration_dataclasses_are_frozen(value: object, field: str) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(value, field, 1.0)


@pytest.mark.parametrize(
    "name", ["lower", "upper", "velocity_limits", "acceleration_limits", "coupling_matrix"]
)
def test_model_arrays_are_read_only(name: str) -> None:
    with pytest.raises(ValueError, match="read-only"):
        getattr(MODEL, name)[0] = 0.0


# ------------------------------------------------------------------ bad configurations


def _joints_with(index: int, **changes: float) -> tuple[JointSpec, ...]:
    joints = list(MODEL.arm.joints)
    joints[index] = dataclasses.replace(joints[index], **changes)
    return tuple(joints)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: JointSpec("x", 1.0, 0.0, 1.0, 1.0), "must be below upper limit"),
        (lambda: JointSpec("x", math.nan, 1.0, 1.0, 1.0), "must be finite"),
        (lambda: JointSpec("x", 0.0, 1.0, -1.0, 1.0), "must be positive"),
        (lambda: ArmConfig(stage_lengths_ft=(11.0, 11.0)), "3 lengths"),  # type: ignore[arg-type]
        (lambda: ArmConfig(link_radii_ft=(0.5,) * 11), "12 radii"),
        (lambda: ArmConfig(joints=MODEL.arm.joints[:19]), "20 JointSpec"),
        (lambda: ArmConfig(joints=MODEL.arm.joints[::-1]), "joint names must be"),
        (lambda: ArmConfig(mast_length_ft=-1.0), "must be positive"),
        (lambda: ArmConfig(z_top_ft=math.inf), "must be positive and finite"),
        (lambda: ArmConfig(tank_clearance_ft=-0.1), "clearances must be >= 0"),
        (lambda: ArmConfig(joints=_joints_with(6, upper=0.1)), "must share their limits"),
        (lambda: ArmConfig(joints=_joints_with(19, velocity=1.0)), "must share their limits"),
        (lambda: TankConfig(radius_ft=0.0), "must be positive"),
        (lambda: TankConfig(dome_apex_ft=29.0), "dome apex must be above the wall top"),
        (lambda: TankConfig(riser_radius_ft=40.0), "riser radius"),
        (lambda: TankConfig(riser_top_ft=38.0), "riser top must be above the dome apex"),
        (lambda: Box("b", (0.0, 0.0, 1.0), (1.0, 0.0, 1.0)), "must be three positive"),
        (lambda: Cylinder("c", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), -1.0), "must be a positive"),
        (lambda: Cylinder("c", (0.0, 0.0, 1.0), (0.0, 0.0, 1.0), 1.0), "must differ"),
        (lambda: Box("b", (0.0, 0.0), (1.0, 1.0, 1.0)), "three numbers"),  # type: ignore[arg-type]
        (lambda: WasteSurface((0.0, 0.0), 1.0, np.ones(4)), "2-D grid"),
        (lambda: WasteSurface((0.0, 0.0), 1.0, -np.ones((2, 2))), ">= 0 ft"),
        (lambda: TankConfig(obstacles=(Box("b", (0, 0, 1), (1, 1, 1)),) * 2), "unique"),
        (lambda: Model(arm=ArmConfig(z_top_ft=38.0)), "must be above the dome apex"),
        (lambda: Model(tank=TankConfig(riser_radius_ft=0.4)), "must fit in the riser"),
    ],
)
def test_bad_configurations_raise_configuration_error(build: object, message: str) -> None:
    with pytest.raises(ConfigurationError, match=message):
        build()  # type: ignore[operator]
