"""The world model file: reading, refusing bad files with their line and field, identity,
edits, scans turned into a height map, and the waste surface's clearance against brute
force."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from emma import default_model
from emma.arm.clearance import FIRST_OBSTACLE, clearance_from_points, contents_distance
from emma.arm.model import Model
from emma.arm.spec import ArmConfig
from emma.arm.tank import Box, Cylinder, TankConfig, WasteSurface
from emma.tables.grid import inside_tank
from emma.world.file import EMPTY, World, WorldFileError, load_world, parse_world, save_world

ROOT = Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "worlds" / "example-tank.toml"

HEADER = 'format = "emma-world/1"\nname = "t"\n'
PIPE = """
[[object]]
name = "pipe"
kind = "cylinder"
start_ft = [10.0, -5.0, 20.0]
end_ft = [10.0, 5.0, 20.0]
radius_ft = 0.5
"""


def flat_grid(height_ft: float, spacing_ft: float = 5.0) -> str:
    n = math.ceil(37.5 / spacing_ft)
    row = "[" + ", ".join([str(height_ft)] * (2 * n + 1)) + "]"
    rows = ",\n".join([row] * (2 * n + 1))
    return (
        f"\n[waste]\norigin_ft = [{-n * spacing_ft}, {-n * spacing_ft}]\n"
        f"spacing_ft = {spacing_ft}\nheights_ft = [\n{rows}\n]\n"
    )


# ------------------------------------------------------------------ reading


def test_the_example_world_reads_with_its_objects_and_a_scanned_waste_surface() -> None:
    world = load_world(EXAMPLE)
    kinds = sorted(o.kind for o in world.objects)
    assert world.name == "example-tank" and kinds == ["cylinder"] * 5
    assert world.waste is not None and world.waste.source == "example-waste.stl"
    assert 0.5 < float(world.waste.heights_ft.min()) < float(world.waste.heights_ft.max()) < 8
    x0, x1, y0, y1 = world.waste.extent_ft
    assert x0 <= -37.5 and y0 <= -37.5 and x1 >= 37.5 and y1 >= 37.5
    assert len(world.hash) == 64 and world.hash == load_world(EXAMPLE).hash


def test_a_grid_waste_surface_and_objects_round_trip_through_the_file(tmp_path: Path) -> None:
    box = '\n[[object]]\nname = "crate"\nkind = "box"\ncenter_ft = [0.0, 20.0, 3.0]\n'
    box += "size_ft = [2.0, 3.0, 4.0]\nyaw_deg = 30.0\n"
    world = parse_world(HEADER + PIPE + box + flat_grid(2.0))
    assert world.object("crate") == Box("crate", (0.0, 20.0, 3.0), (2.0, 3.0, 4.0), 30.0)
    save_world(world, tmp_path / "w.toml")
    again = load_world(tmp_path / "w.toml")
    assert again.hash == world.hash and again.describe() == world.describe()


def test_the_hash_is_the_geometry_only() -> None:
    world = parse_world(HEADER + PIPE)
    renamed = parse_world(HEADER.replace('"t"', '"other"') + "revision = 7\n" + PIPE)
    moved = parse_world(HEADER + PIPE.replace("20.0]", "21.0]"))
    assert renamed.hash == world.hash != moved.hash != EMPTY.hash


def test_the_empty_world_leaves_the_model_and_its_hash_as_they_were() -> None:
    assert EMPTY.model().hash == default_model().hash
    assert EMPTY.model().tank.is_empty


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("name = 'x'\n", "missing format"),
        (HEADER + "colour = 3\n", ":3: the file: unknown field 'colour'; allowed: description"),
        (
            HEADER + PIPE.replace("radius_ft = 0.5", "radius_ft = -1"),
            ":9: object[0]: pipe: radius_ft must be a positive",
        ),
        (HEADER + PIPE.replace("radius_ft = 0.5", 'radius_ft = "0.5"'), ":9: object[0].radius_ft"),
        (HEADER + PIPE.replace("radius_ft = 0.5", "radius_ft = true"), "must be a finite number"),
        (
            HEADER + PIPE.replace("[10.0, 5.0, 20.0]", "[10.0, 5.0]"),
            ":8: object[0].end_ft must be 3",
        ),
        (HEADER + PIPE.replace('"cylinder"', '"cone"'), ":6: object[0].kind must be 'cylinder'"),
        (HEADER + PIPE.replace("radius_ft", "radius"), "object[0]: unknown field 'radius'"),
        (HEADER + PIPE + PIPE, ":12: object[1].name 'pipe' is already object[0]'s"),
        (HEADER + PIPE.replace('"pipe"', '"no spaces"'), ":5: object[0].name must match"),
        (HEADER + "x = [1,\n", "not valid TOML"),
        (HEADER.replace("emma-world/1", "emma-world/9"), ":1: format must be 'emma-world/1'"),
        (HEADER + flat_grid(2.0, 5.0).replace("[-40.0, -40.0]", "[-10.0, -40.0]"), "must cover"),
        (HEADER + flat_grid(31.0), "below the wall top"),
        (HEADER + flat_grid(-1.0), "must be >= 0 ft"),
        (HEADER + '\n[waste]\nmesh = "scan.xyz"\n', "waste.mesh must be a file name ending"),
        (HEADER + '\n[waste]\nmesh = "absent.stl"\n', "no such file"),
    ],
)
def test_a_bad_world_file_is_refused_with_its_line_and_field(text: str, expected: str) -> None:
    with pytest.raises(WorldFileError) as error:
        parse_world(text, source="w.toml", folder=Path("/nonexistent"))
    assert expected in str(error.value)
    assert str(error.value).startswith("w.toml")


def test_an_unreadable_or_missing_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(WorldFileError, match="no such world file"):
        load_world(tmp_path / "absent.toml")
    (tmp_path / "bad.toml").write_bytes(b"\xff\xfe name")
    with pytest.raises(WorldFileError, match="UTF-8"):
        load_world(tmp_path / "bad.toml")


def test_edits_make_new_revisions() -> None:
    world = parse_world(HEADER + PIPE)
    moved = world.with_object(world.object("pipe").moved((0.0, 0.0, 1.0)))  # type: ignore[union-attr]
    assert moved.revision == world.revision + 1 and moved.hash != world.hash
    assert [o.name for o in moved.objects] == ["pipe"]
    gone = moved.without_object("pipe")
    assert gone.objects == () and gone.hash == EMPTY.hash
    with pytest.raises(KeyError):
        gone.without_object("pipe")


# ------------------------------------------------------------------ scans


def _surface_mesh(spacing_ft: float) -> tuple[trimesh.Trimesh, object]:
    axis = np.arange(-40.0, 40.0 + 1e-9, spacing_ft)
    X, Y = np.meshgrid(axis, axis)

    def height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return 3.0 + 0.05 * x + 0.5 * np.sin(x / 5.0) * np.cos(y / 7.0)

    Z = height(X, Y)
    idx = np.arange(Z.size).reshape(Z.shape)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    faces = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3)
    mesh = trimesh.Trimesh(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]), faces, process=False)
    return mesh, height


@pytest.mark.parametrize("suffix", [".stl", ".ply", ".obj"])
def test_a_scanned_mesh_becomes_the_height_map_of_its_surface(tmp_path: Path, suffix: str) -> None:
    mesh, height = _surface_mesh(2.0)
    mesh.export(tmp_path / f"scan{suffix}")
    text = HEADER + f'\n[waste]\nmesh = "scan{suffix}"\nspacing_ft = 1.0\n'
    (tmp_path / "w.toml").write_text(text)
    world = load_world(tmp_path / "w.toml")
    assert world.waste is not None
    xs = world.waste.origin_ft[0] + np.arange(world.waste.shape[1])
    ys = world.waste.origin_ft[1] + np.arange(world.waste.shape[0])
    X, Y = np.meshgrid(xs, ys)
    # The mesh is linear between its 2-ft vertices: within the curvature of the function.
    assert np.abs(world.waste.heights_ft - height(X, Y)).max() < 0.06  # type: ignore[operator]


def test_a_point_cloud_in_metres_is_binned_and_its_holes_filled(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    points_ft = np.column_stack(
        [rng.uniform(-39, 39, 40000), rng.uniform(-39, 39, 40000), np.full(40000, 3.0)]
    )
    points_ft[:, 2] += 0.02 * points_ft[:, 0]
    keep = np.hypot(points_ft[:, 0] - 10, points_ft[:, 1]) > 4.0  # a hole in the scan
    trimesh.PointCloud(points_ft[keep] * 0.3048).export(tmp_path / "cloud.ply")
    text = HEADER + '\n[waste]\nmesh = "cloud.ply"\nspacing_ft = 2.0\nunits = "m"\n'
    world = parse_world(text, folder=tmp_path)
    assert world.waste is not None
    inside_hole = world.waste.height_at(np.array([10.0]), np.array([0.0]))
    assert 3.0 < float(inside_hole[0]) < 3.4  # filled from the nearest scanned nodes
    assert world.waste_source == {"mesh": "cloud.ply", "spacing_ft": 2.0, "units": "m"}


def test_a_file_that_is_not_a_mesh_is_refused(tmp_path: Path) -> None:
    (tmp_path / "scan.stl").write_bytes(b"solid nothing here\n garbage")
    text = HEADER + '\n[waste]\nmesh = "scan.stl"\n'
    with pytest.raises(WorldFileError, match=r"waste\.mesh: .*scan\.stl"):
        parse_world(text, source="w.toml", folder=tmp_path)


# ------------------------------------------------------------------ clearance


def _wavy_waste() -> WasteSurface:
    axis = np.arange(-38.0, 38.0 + 1e-9, 1.0)
    X, Y = np.meshgrid(axis, axis)
    return WasteSurface((-38.0, -38.0), 1.0, 3.0 + 0.05 * X + 0.6 * np.sin(X / 3) * np.cos(Y / 4))


def test_waste_clearance_matches_brute_force_sampling() -> None:
    waste = _wavy_waste()
    model = Model(tank=TankConfig(waste=waste))
    rng = np.random.default_rng(11)
    q = rng.uniform(model.lower, model.upper, size=(4000, 20))
    points = model.chain_points(q)
    c = clearance_from_points(model, points)
    near = np.flatnonzero((c.tank_surface == FIRST_OBSTACLE) & (c.tank_ft > 0))[:20]
    under = np.flatnonzero((c.tank_surface == FIRST_OBSTACLE) & (c.tank_ft < 0))[:5]
    assert len(near) == 20 and len(under) == 5  # the sample reaches the waste, and dips in
    near = np.concatenate([near, under])
    fine = np.arange(-38.0, 38.0 + 1e-9, 0.05)
    FX, FY = np.meshgrid(fine, fine)
    surface = np.column_stack([FX.ravel(), FY.ravel(), waste.height_at(FX, FY).ravel()])
    tree = cKDTree(surface)
    radii = np.asarray(model.arm.link_radii_ft)
    compared = 0
    for n in near:
        samples = points[n, 1:-1, None] + np.linspace(0, 1, 101)[:, None] * (
            points[n, 2:, None] - points[n, 1:-1, None]
        )
        under = samples[..., 2] < waste.height_at(samples[..., 0], samples[..., 1])
        if under.any():
            assert float(c.tank_ft[n]) < -radii.min() + 1e-9
            continue
        d, _ = tree.query(samples.reshape(-1, 3))
        brute = (d.reshape(11, 101).min(axis=1) - radii[1:]).min()
        # The fine sampling is 0.05 ft apart: a sampled distance is too long by < 0.036 ft.
        assert float(c.tank_ft[n]) - 1e-9 <= brute <= float(c.tank_ft[n]) + 0.04, n
        compared += 1
    assert compared >= 20


def test_an_object_and_the_waste_are_named_as_the_nearest_surface() -> None:
    # Stages of 4 ft: hanging straight, the TCP (gripper's end, radius 0.2) is at (0, 0, 3).
    arm = ArmConfig(stage_lengths_ft=(4.0, 4.0, 4.0))
    pipe = Cylinder("pipe", (-5.0, 0.0, 1.5), (5.0, 0.0, 1.5), 0.3)  # 1.2 ft under the TCP
    far = Box("far", (30.0, 0.0, 2.0), (1.0, 1.0, 1.0))
    axis = np.arange(-38.0, 38.0 + 1e-9, 19.0)
    waste = WasteSurface((-38.0, -38.0), 19.0, np.full((len(axis), len(axis)), 0.5))
    model = Model(arm=arm, tank=TankConfig(obstacles=(far, pipe), waste=waste))
    c = model.clearance(np.zeros(20))
    assert float(c.tank_ft) == pytest.approx(1.5 - 0.3 - 0.2, abs=1e-9)
    assert int(c.tank_surface) == FIRST_OBSTACLE + 1
    assert "gripper to pipe (cylinder)" in c.describe(model.tank)
    without_pipe = Model(arm=arm, tank=TankConfig(obstacles=(far,), waste=waste))
    c = without_pipe.clearance(np.zeros(20))
    assert float(c.tank_ft) == pytest.approx(3.0 - 0.5 - 0.2, abs=1e-9)
    assert "gripper to waste surface" in c.describe(without_pipe.tank)


def test_grid_nodes_under_the_waste_or_in_an_object_are_outside() -> None:
    waste = _wavy_waste()
    pipe = Cylinder("pipe", (20.0, -5.0, 15.0), (20.0, 5.0, 15.0), 1.0)
    model = Model(tank=TankConfig(obstacles=(pipe,), waste=waste))
    points = np.array([[20.0, 0.0, 15.0], [20.0, 0.0, 17.0], [25.0, 0.0, 0.5], [25.0, 0.0, 9.0]])
    assert inside_tank(model, points).tolist() == [False, True, False, True]
    d = contents_distance(model.tank, points)
    assert d[0] == pytest.approx(-1.0) and d[1] == pytest.approx(1.0) and d[2] < 0 < d[3]


def test_a_world_whose_waste_reaches_the_wall_top_does_not_fit() -> None:
    axis = np.arange(-38.0, 38.0 + 1e-9, 19.0)
    tall = WasteSurface((-38.0, -38.0), 19.0, np.full((len(axis), len(axis)), 30.5))
    with pytest.raises(WorldFileError, match="below the wall top"):
        World(name="tall", waste=tall).model()


def test_a_self_contained_copy_of_a_scanned_world_is_the_same_model(tmp_path: Path) -> None:
    world = load_world(EXAMPLE)
    save_world(world, tmp_path / "copy.toml", self_contained=True)
    text = (tmp_path / "copy.toml").read_text()
    assert "mesh =" not in text and 'source = "example-waste.stl"' in text
    copy = load_world(tmp_path / "copy.toml")  # reads without the mesh next to it
    assert copy.hash == world.hash and copy.model().hash == world.model().hash


def test_an_object_wholly_outside_the_tank_does_not_fit() -> None:
    far = Cylinder("far", (50.0, 0.0, 0.0), (50.0, 0.0, 9.0), 0.5)
    with pytest.raises(WorldFileError, match="wholly outside the tank"):
        World(name="far", objects=(far,)).model()
    grazing = Cylinder("grazing", (37.9, 0.0, 0.0), (37.9, 0.0, 9.0), 0.5)
    World(name="grazing", objects=(grazing,)).model()  # reaches in: accepted
