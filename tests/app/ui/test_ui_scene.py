import numpy as np
import pytest
import trimesh
import viser
import viser.transforms as vtf

from app.scene import meshes as _meshes
from app.ui._scene import ARM_ROOT, StationScene, link_node_name
from emma import LINK_NAMES, default_model


@pytest.fixture(scope="module")
def server():
    server = viser.ViserServer(host="127.0.0.1", port=18300, verbose=False)
    yield server
    server.stop()


def test_link_body_spans_the_link_with_round_ends():
    body = _meshes.link_body(11.0, 0.5)
    assert isinstance(body, trimesh.Trimesh)
    np.testing.assert_allclose(body.bounds[:, 2], [-0.5, 11.5], atol=1e-9)
    np.testing.assert_allclose(body.bounds[:, 0], [-0.5, 0.5], atol=1e-3)


def test_joints_are_hinges_for_stages_and_collars_for_couplings():
    radius = 0.5
    assert _meshes.joint_mesh(0, radius) is None
    pin = _meshes.joint_mesh(1, radius)
    assert pin is not None and pin.extents[1] > pin.extents[0]  # along local y
    collar = _meshes.joint_mesh(5, radius)
    assert collar is not None and collar.extents[0] > 2 * radius
    assert _meshes.joint_mesh(11, radius) is None


def test_dome_outline_lies_on_the_dome_or_the_floor():
    tank = default_model().tank
    segments = _meshes.dome_outline(tank)
    points = segments.reshape(-1, 3)
    on_floor = np.isclose(points[:, 2], 0.0)
    center = np.array([0.0, 0.0, tank.dome_center_z_ft])
    distance = np.linalg.norm(points[~on_floor] - center, axis=1)
    np.testing.assert_allclose(distance, tank.dome_radius_ft, rtol=1e-9)
    assert points[:, 2].max() == pytest.approx(tank.dome_apex_ft)
    assert np.hypot(points[:, 0], points[:, 1]).max() == pytest.approx(tank.radius_ft)


def test_arm_links_are_posed_from_the_model(server):
    model = default_model()
    scene = StationScene(server, model)
    q = np.zeros(20)
    q[1:4] = np.radians([10.0, 20.0, 30.0])
    q[0] = 0.7
    assert scene.set_arm(q, "ok")
    T = model.link_frames(q)
    for k in range(len(LINK_NAMES)):
        handle = scene.arm._frames[k]
        assert handle.name == link_node_name(ARM_ROOT, k)
        np.testing.assert_allclose(handle.position, T[k, :3, 3], atol=1e-6)
        R = vtf.SO3(np.asarray(handle.wxyz)).as_matrix()
        np.testing.assert_allclose(R, T[k, :3, :3], atol=1e-6)
    np.testing.assert_allclose(scene.tcp.position, model.tcp(q), atol=1e-6)
    # Unchanged pose and status: nothing to send.
    assert not scene.set_arm(q, "ok")


def test_arm_turns_the_warning_colour_when_stopped_and_back(server):
    scene = StationScene(server, default_model())
    q = np.zeros(20)
    scene.set_arm(q, "stopped")
    assert {tuple(b.color) for b in scene.arm._bodies} == {(230, 40, 40)}
    scene.set_arm(q, "limited")
    assert {tuple(b.color) for b in scene.arm._bodies} == {(245, 190, 0)}
    scene.set_arm(q, "ok")
    assert len({tuple(b.color) for b in scene.arm._bodies}) > 1


def test_table_nodes_split_reached_and_unreached(server):
    scene = StationScene(server, default_model())
    nodes = np.arange(4 * 3 * 3, dtype=float).reshape(4, 3, 3)
    inside = np.ones((4, 3), bool)
    inside[0, 0] = False
    reached = np.ones((4, 3), bool)
    reached[1, :] = False
    scene.set_table_nodes(
        nodes,
        inside=inside,
        reached=reached,
        error_ft=np.full((4, 3), 0.01),
        penalty=np.linspace(0, 1, 12).reshape(4, 3),
        plane=True,
    )
    assert scene._nodes is not None and scene._unreached is not None
    assert scene._nodes.points.shape == (8, 3)
    assert scene._unreached.points.shape == (3, 3)
    error_colors = np.array(scene._nodes.colors)
    scene.set_node_coloring("penalty")
    assert not np.array_equal(error_colors, scene._nodes.colors)


def test_path_is_drawn_replaced_and_removed(server):
    scene = StationScene(server, default_model())
    scene.set_path(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float))
    assert scene._path is not None and scene._path.points.shape == (2, 2, 3)
    scene.set_path(np.array([[0, 0, 0], [1, 1, 0]], float))
    assert scene._path.points.shape == (1, 2, 3)
    scene.set_path(None)
    assert scene._path is None


def test_the_contents_are_drawn_where_they_are_and_the_waste_by_height():
    from emma.arm.tank import Box, Cylinder, TankConfig, WasteSurface

    pipe = Cylinder("pipe", (10.0, -5.0, 20.0), (10.0, 5.0, 20.0), 0.5)
    crate = Box("crate", (-15.0, 5.0, 2.0), (2.0, 4.0, 4.0), 90.0)
    pipe_mesh, crate_mesh = _meshes.object_mesh(pipe), _meshes.object_mesh(crate)
    np.testing.assert_allclose(pipe_mesh.bounds, [[9.5, -5.0, 19.5], [10.5, 5.0, 20.5]], atol=1e-6)
    # Turned a quarter round: its 2-ft side now lies along y.
    np.testing.assert_allclose(crate_mesh.bounds, [[-17.0, 4.0, 0.0], [-13.0, 6.0, 4.0]], atol=1e-9)
    axis = np.arange(-38.0, 38.0 + 1e-9, 2.0)
    X, _ = np.meshgrid(axis, axis)
    waste = WasteSurface((-38.0, -38.0), 2.0, 1.0 + 0.05 * (X + 38.0))
    tank = TankConfig(waste=waste)
    mesh = _meshes.waste_mesh(waste, tank)
    assert np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1]).max() <= tank.radius_ft + 1e-9
    colours = np.asarray(mesh.visual.vertex_colors)[:, :3].astype(float)
    low, high = np.argmin(mesh.vertices[:, 2]), np.argmax(mesh.vertices[:, 2])
    assert colours[low][2] > colours[low][0] and colours[high][0] > colours[high][2]  # blue, red
