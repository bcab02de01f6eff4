"""What Foxglove's 3-D panel draws: the arm's link frames, and the arm, tank and contents.

- `frame_transforms`: every link's pose (and the TCP's) as `foxglove.FrameTransforms`,
  each a child of `world` (the tank frame: origin at the floor's centre, z up), named as
  the URDF names them (`emma.arm.spec.LINK_NAMES`, `tcp`), so that `emma export-urdf`'s
  model and a recording agree.
- `scene_update`: the tank (wall, floor, dome, riser), its contents (objects, waste
  surface) in `world`, and each link's body in its own frame, so the arm moves with the
  frames; sent as each file starts and when the world changes.

Both in metres (Foxglove's unit), from the station's feet; the station's own channels
(`/emma/state`, `/emma/world`) stay in feet, exactly as published.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from foxglove import messages as fox
from scipy.spatial.transform import Rotation

from app.scene import meshes, palette
from emma.arm.model import Model
from emma.arm.spec import LINK_NAMES, ArmConfig
from emma.arm.tank import TankConfig

Rgba = tuple[float, float, float, float]
"""r, g, b 0-255 (the station's palette), alpha 0-1."""

METRES_PER_FOOT = 0.3048
WORLD_FRAME = "world"
TCP_FRAME = "tcp"


def frame_transforms(model: Model, q: np.ndarray, stamp: fox.Timestamp) -> fox.FrameTransforms:
    """The poses of the 12 links and of the TCP for angles `q` (20,), at `stamp`."""
    frames = np.concatenate([model.link_frames(q), model.tcp_frame(q)[None]], axis=0)
    quaternions = Rotation.from_matrix(frames[:, :3, :3]).as_quat()  # x, y, z, w
    positions = frames[:, :3, 3] * METRES_PER_FOOT
    names = (*LINK_NAMES, TCP_FRAME)
    return fox.FrameTransforms(
        transforms=[
            fox.FrameTransform(
                timestamp=stamp,
                parent_frame_id=WORLD_FRAME,
                child_frame_id=name,
                translation=fox.Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                rotation=fox.Quaternion(x=float(r[0]), y=float(r[1]), z=float(r[2]), w=float(r[3])),
            )
            for name, p, r in zip(names, positions, quaternions, strict=True)
        ]
    )


def scene_update(arm: ArmConfig, tank: TankConfig, stamp: fox.Timestamp) -> fox.SceneUpdate:
    """The whole scene: the arm's links (in their frames), the tank and its contents."""
    entities = [
        _entity(name, name, stamp, [(body, (*color, 1.0))])
        for name, body, color in zip(
            LINK_NAMES, meshes.arm_link_meshes(arm), palette.link_colors(), strict=True
        )
    ]
    tank_parts: list[tuple[trimesh.Trimesh, Rgba | None]] = [
        (meshes.tank_wall(tank), (*palette.TANK_WALL, 0.25)),
        (meshes.tank_floor(tank), (*palette.TANK_FLOOR, 1.0)),
        (meshes.riser(tank), (*palette.RISER, 1.0)),
    ]
    dome = _segments(meshes.dome_outline(tank), palette.DOME_OUTLINE)
    entities.append(_entity("tank", WORLD_FRAME, stamp, tank_parts, lines=[dome]))
    for obstacle in tank.obstacles:
        entities.append(
            _entity(
                f"object/{obstacle.name}",
                WORLD_FRAME,
                stamp,
                [(meshes.object_mesh(obstacle), (*palette.CONTENTS, 1.0))],
            )
        )
    if tank.waste is not None:
        entities.append(
            _entity("waste", WORLD_FRAME, stamp, [(meshes.waste_mesh(tank.waste, tank), None)])
        )
    # Deleting every entity first: a world edit's removed object goes from the 3-D panel.
    deletion = fox.SceneEntityDeletion(timestamp=stamp, type=fox.SceneEntityDeletionType.All)
    return fox.SceneUpdate(deletions=[deletion], entities=entities)


def _entity(
    entity_id: str,
    frame: str,
    stamp: fox.Timestamp,
    parts: Sequence[tuple[trimesh.Trimesh, Rgba | None]],
    *,
    lines: list[fox.LinePrimitive] | None = None,
) -> fox.SceneEntity:
    return fox.SceneEntity(
        timestamp=stamp,
        frame_id=frame,
        id=entity_id,
        frame_locked=True,
        triangles=[_triangles(mesh, color) for mesh, color in parts],
        lines=lines or [],
    )


def _triangles(mesh: trimesh.Trimesh, color: Rgba | None) -> fox.TriangleListPrimitive:
    """An indexed triangle list in metres; `color` (r, g, b 0-255, alpha 0-1) or the mesh's
    own vertex colours (None)."""
    vertices = np.asarray(mesh.vertices) * METRES_PER_FOOT
    points = [fox.Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in vertices]
    indices = [int(k) for k in np.asarray(mesh.faces, dtype=np.int64).ravel()]
    if color is None:
        rgba = np.asarray(mesh.visual.vertex_colors, dtype=float) / 255.0  # type: ignore[union-attr]
        colors = [fox.Color(r=r, g=g, b=b, a=a) for r, g, b, a in rgba]
        return fox.TriangleListPrimitive(points=points, colors=colors, indices=indices)
    return fox.TriangleListPrimitive(points=points, color=_color(color), indices=indices)


def _segments(segments: np.ndarray, rgb: tuple[int, int, int]) -> fox.LinePrimitive:
    """Line segments `(S, 2, 3)` ft as one line list."""
    points = [
        fox.Point3(x=float(x), y=float(y), z=float(z))
        for x, y, z in segments.reshape(-1, 3) * METRES_PER_FOOT
    ]
    return fox.LinePrimitive(
        type=fox.LinePrimitiveLineType.LineList,
        thickness=2.0,
        scale_invariant=True,
        points=points,
        color=_color((*rgb, 1.0)),
    )


def _color(rgba: tuple[float, ...]) -> fox.Color:
    r, g, b, a = rgba
    return fox.Color(r=r / 255.0, g=g / 255.0, b=b / 255.0, a=float(a))


__all__ = ["METRES_PER_FOOT", "TCP_FRAME", "WORLD_FRAME", "frame_transforms", "scene_update"]
