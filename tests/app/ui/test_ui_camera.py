"""Camera presets: the side-on view is square to the arm's plane at every mast angle; the
overview frames the whole tank; the gripper camera looks along the gripper."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.ui._camera import VIEWS, camera_pose, gripper_camera, side_on_stale
from emma import default_model
from emma.control.controller import home_q

MODEL = default_model()


@pytest.mark.parametrize("mast_deg", [-170.0, -90.0, 0.0, 37.0, 150.0])
def test_side_on_looks_square_to_the_arms_plane(mast_deg: float) -> None:
    q = home_q(MODEL).copy()
    q[0] = math.radians(mast_deg)
    pose = camera_pose("Side-on", q=q, model=MODEL)
    view = pose.look_at - pose.position
    plane = np.array([math.cos(q[0]), math.sin(q[0]), 0.0])
    # The view direction is horizontal and square to the plane: the arm is seen side-on.
    assert abs(view @ plane) < 1e-9 and abs(view[2]) < 1e-9
    # Its subject (half way out along the arm) is in view, left of the middle (the panel).
    tcp = np.asarray(MODEL.tcp(q))
    subject = 0.5 * float(np.hypot(*tcp[:2])) * plane
    offset = pose.look_at[:2] - subject[:2]
    assert float(np.linalg.norm(offset)) < 0.3 * float(np.linalg.norm(view))


def test_the_overview_frames_the_whole_tank_and_every_preset_is_defined() -> None:
    q = home_q(MODEL)
    pose = camera_pose("Overview", q=q, model=MODEL)
    distance = float(np.linalg.norm(pose.position - pose.look_at))
    # The tank's bounding sphere seen within a 50-degree field of view.
    sphere = math.hypot(MODEL.tank.radius_ft, MODEL.tank.dome_apex_ft / 2)
    assert math.degrees(2 * math.asin(sphere / distance)) < 50.0
    for view in VIEWS:
        assert np.all(np.isfinite(camera_pose(view, q=q, model=MODEL).position))
    with pytest.raises(ValueError, match="not one of"):
        camera_pose("Fisheye", q=q, model=MODEL)


def test_the_gripper_camera_sits_on_the_gripper_looking_along_it() -> None:
    q = home_q(MODEL)
    wxyz, position = gripper_camera(q, MODEL)
    tcp = np.asarray(MODEL.tcp(q))
    assert float(np.linalg.norm(tcp - position)) == pytest.approx(
        MODEL.arm.gripper_length_ft, rel=1e-6
    )
    import viser.transforms as vtf

    forward = vtf.SO3(np.asarray(wxyz)).as_matrix()[:, 2]
    np.testing.assert_allclose(
        forward, (tcp - position) / np.linalg.norm(tcp - position), atol=1e-9
    )


def test_a_side_on_camera_turns_once_the_mast_has_turned() -> None:
    assert side_on_stale(0.1, None, tolerance_rad=0.02)
    assert not side_on_stale(0.10, 0.11, tolerance_rad=0.02)
    assert side_on_stale(3.13, -3.13, tolerance_rad=0.01)  # across +-180: 0.0132 rad
