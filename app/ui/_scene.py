"""The shared 3-D scene: tank, riser, the arm, its ghost at the target, path and grid nodes.

Everything here is drawn once for all browsers (`server.scene`); the target gizmo is per
browser and lives in `app.ui._gizmo`. Update methods send only what changed, and the
caller wraps one update in `server.atomic()` so a pose reaches the browser whole.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
import trimesh
import viser
import viser.transforms as vtf

from app.scene import meshes as _meshes
from app.scene import palette as _palette
from emma.arm.model import Model
from emma.arm.spec import LINK_NAMES
from emma.arm.tank import TankConfig

ArmStatus = Literal["ok", "limited", "stopped"]
NodeColoring = Literal["error", "penalty"]

POSE_TOLERANCE_RAD = 1e-5
"""Joint motion below this (0.0006 deg) is not sent to the browsers."""
PATH_PX = 9.0
"""Width of the planned path on screen (pixels): reads at every zoom, beside the gizmo."""

ARM_ROOT = "/arm"
GHOST_ROOT = "/ghost"
COMMANDED_ROOT = "/commanded"
TCP_NAME = "/tcp"
PATH_NAME = "/path"
NODES_ROOT = "/table"


def link_node_name(root: str, link: int) -> str:
    """Scene name of link `link` (0..11) under `root`, for example `/arm/stage1`."""
    return f"{root}/{LINK_NAMES[link]}"


def _add_mesh(
    scene: viser.SceneApi,
    name: str,
    mesh: trimesh.Trimesh,
    *,
    color: _palette.Rgb,
    opacity: float | None = None,
    side: Literal["front", "back", "double"] = "front",
) -> viser.MeshHandle:
    # Plain meshes (not GLB) so that a colour change is one small message. No shadows:
    # they cost the browser a second pass per frame and tell an operator little here.
    return scene.add_mesh_simple(
        name,
        np.asarray(mesh.vertices, dtype=np.float32),
        np.asarray(mesh.faces, dtype=np.uint32),
        color=color,
        opacity=opacity,
        side=side,
        cast_shadow=False,
        receive_shadow=False,
    )


class ArmView:
    """One drawing of the arm: a frame per link (posed from `Model.link_frames`), with a
    body mesh and a joint mesh (hinge pin or coupling collar) as its children."""

    def __init__(
        self,
        scene: viser.SceneApi,
        model: Model,
        *,
        root: str,
        opacity: float | None = None,
        color: _palette.Rgb | None = None,
    ) -> None:
        self._model = model
        self._root = root
        self._stage_colors = _palette.link_colors() if color is None else (color,) * 12
        self._frames: list[viser.FrameHandle] = []
        self._bodies: list[viser.MeshHandle] = []
        self._joints: list[viser.MeshHandle] = []
        self._color_key: object = None
        self._last_q: np.ndarray | None = None
        bodies = _meshes.arm_link_meshes(model.arm)
        for k, body in enumerate(bodies):
            name = link_node_name(root, k)
            self._frames.append(scene.add_frame(name, show_axes=False))
            self._bodies.append(
                _add_mesh(
                    scene,
                    f"{name}/body",
                    body,
                    color=self._stage_colors[k],
                    opacity=opacity,
                )
            )
            joint = _meshes.joint_mesh(k, model.arm.link_radii_ft[k])
            if joint is not None:
                self._joints.append(
                    _add_mesh(
                        scene,
                        f"{name}/joint",
                        joint,
                        color=_palette.shade(self._stage_colors[k], 0.55),
                        opacity=opacity,
                    )
                )

    @property
    def visible(self) -> bool:
        return self._frames[0].visible

    @visible.setter
    def visible(self, visible: bool) -> None:
        for frame in self._frames:
            if frame.visible != visible:
                frame.visible = visible

    def set_pose(self, q: np.ndarray) -> bool:
        """Pose the links at `q` (20,) rad. Returns False (and sends nothing) if no joint
        moved by more than `POSE_TOLERANCE_RAD` (a servo settling is not news)."""
        q = np.asarray(q, dtype=float)
        if self._last_q is not None and np.allclose(
            q, self._last_q, rtol=0.0, atol=POSE_TOLERANCE_RAD
        ):
            return False
        self._last_q = q.copy()
        T = self._model.link_frames(q)
        wxyz = vtf.SO3.from_matrix(T[:, :3, :3]).wxyz
        for k, frame in enumerate(self._frames):
            frame.wxyz = wxyz[k]
            frame.position = T[k, :3, 3]
        return True

    def set_color(self, color: _palette.Rgb | None) -> None:
        """Paint every link `color`, or back to the stage colours with None."""
        if color == self._color_key:
            return
        self._color_key = color
        for k, body in enumerate(self._bodies):
            body.color = self._stage_colors[k] if color is None else color


class StationScene:
    """The whole shared scene; each setter sends only what changed."""

    def __init__(self, server: viser.ViserServer, model: Model) -> None:
        self._server = server
        self._model = model
        scene = server.scene
        scene.set_up_direction("+z")
        # Lights without shadow maps and without viser's default environment map (image-based
        # lighting): a shadow pass per light and the environment's per-pixel lookups are
        # what make a frame slow on machines without a GPU (software WebGL draws the scene
        # in about a third of the time without them). A hemisphere light fills in instead.
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.configure_environment_map(None)
        scene.add_light_hemisphere(
            "/lights/fill",
            sky_color=(255, 255, 255),
            ground_color=_palette.TANK_FLOOR,
            intensity=1.6,
            position=(0.0, 0.0, 1.0),
        )
        self._add_tank(scene)
        self.arm = ArmView(scene, model, root=ARM_ROOT)
        self.ghost = ArmView(scene, model, root=GHOST_ROOT, opacity=0.55, color=_palette.GHOST)
        self.ghost.visible = False
        self.commanded = ArmView(
            scene, model, root=COMMANDED_ROOT, opacity=0.35, color=_palette.COMMANDED
        )
        self.commanded.visible = False
        self._ghost_snapped = False
        self._ghost_look = "target"
        self.tcp = scene.add_frame(TCP_NAME, axes_length=1.5, axes_radius=0.06, origin_radius=0.12)
        self._path: viser.LineSegmentsHandle | None = None
        self._path_key: bytes | None = None
        self._nodes_frame = scene.add_frame(NODES_ROOT, show_axes=False)
        self._nodes: viser.PointCloudHandle | None = None
        self._unreached: viser.PointCloudHandle | None = None
        self._node_values: dict[str, np.ndarray] = {}
        self._coloring: NodeColoring = "error"
        self._plane_table = False
        self._mast_rad = 0.0
        self._status: ArmStatus = "ok"
        self._last_tcp: np.ndarray | None = None

    # ------------------------------------------------------------------ static parts

    def _add_tank(self, scene: viser.SceneApi) -> None:
        tank = self._model.tank
        _add_mesh(
            scene,
            "/tank/wall",
            _meshes.tank_wall(tank),
            color=_palette.TANK_WALL,
            opacity=0.12,
            side="double",
        )
        _add_mesh(
            scene,
            "/tank/floor",
            _meshes.tank_floor(tank),
            color=_palette.TANK_FLOOR,
            opacity=0.55,
        )
        scene.add_line_segments(
            "/tank/dome",
            _meshes.dome_outline(tank).astype(np.float32),
            colors=_palette.DOME_OUTLINE,
            thickness=2.0,
            thickness_units="screen",
        )
        _add_mesh(scene, "/tank/riser", _meshes.riser(tank), color=_palette.RISER)
        self._contents: list[Any] = []
        self.set_contents(tank)

    def set_contents(self, tank: TankConfig) -> None:
        """Draw the tank's contents (again, after an edit of the world): objects solid,
        each by its name, the waste surface coloured by height."""
        scene = self._server.scene
        for handle in self._contents:
            handle.remove()
        self._contents = [
            _add_mesh(scene, f"/world/{o.name}", _meshes.object_mesh(o), color=_palette.CONTENTS)
            for o in tank.obstacles
        ]
        if tank.waste is not None:
            waste = _meshes.waste_mesh(tank.waste, tank)
            self._contents.append(
                scene.add_mesh_trimesh(
                    "/world/waste", waste, cast_shadow=False, receive_shadow=False
                )
            )

    # ------------------------------------------------------------------ live parts

    def set_arm(self, q: np.ndarray, status: ArmStatus) -> bool:
        """Pose the arm at the measured `q` (20,) rad and colour it by `status`.

        Returns True if anything was sent.
        """
        moved = self.arm.set_pose(q)
        if moved:
            T = self._model.tcp_frame(np.asarray(q, dtype=float))
            self.tcp.wxyz = vtf.SO3.from_matrix(T[:3, :3]).wxyz
            self.tcp.position = T[:3, 3]
            if self._plane_table:
                self._set_mast(float(q[0]))
        if status != self._status:
            self._status = status
            color = {"ok": None, "limited": _palette.LIMITED, "stopped": _palette.WARNING}
            self.arm.set_color(color[status])
            return True
        return moved

    def set_commanded(self, q: np.ndarray | None) -> None:
        """Show the commanded arm at `q` (20,) rad beside the measured one, or hide it."""
        if q is None:
            self.commanded.visible = False
            return
        self.commanded.set_pose(q)
        self.commanded.visible = True

    def set_ghost(
        self, q: np.ndarray | None, *, snapped: bool = False, preview: bool = False
    ) -> None:
        """Show the arm at the target's IK solution `q` (20,) rad, or hide it (None).

        `snapped`: the target was outside the workspace and the ghost is at the nearest
        reachable point (drawn in another colour).
        """
        if q is None:
            self.ghost.visible = False
            return
        self.ghost.set_pose(q)
        look = "preview" if preview else "snapped" if snapped else "target"
        if look != self._ghost_look:
            self._ghost_look = look
            self._ghost_snapped = snapped and not preview
            colour = {"preview": _palette.GHOST_PREVIEW, "snapped": _palette.GHOST_SNAPPED}
            self.ghost.set_color(colour.get(look))
        self.ghost.visible = True

    def set_path(self, points_ft: np.ndarray | None) -> None:
        """Draw the planned path through `points_ft` (M, 3), or remove it (None / M < 2)."""
        if points_ft is None or len(points_ft) < 2:
            if self._path is not None:
                self._path.remove()
                self._path = None
                self._path_key = None
            return
        points = np.asarray(points_ft, dtype=np.float32)
        key = points.tobytes()
        if key == self._path_key:
            return
        self._path_key = key
        segments = np.stack([points[:-1], points[1:]], axis=1)
        if self._path is None:
            self._path = self._server.scene.add_line_segments(
                PATH_NAME,
                segments,
                colors=_palette.PATH,
                thickness=PATH_PX,
                thickness_units="screen",
            )
        else:
            self._path.points = segments

    def set_table_nodes(
        self,
        nodes_ft: np.ndarray,
        *,
        inside: np.ndarray,
        reached: np.ndarray,
        error_ft: np.ndarray,
        penalty: np.ndarray,
        plane: bool,
    ) -> None:
        """Draw a table's grid nodes: reached ones coloured by error or penalty, the ones
        that are targets but were not reached as red diamonds.

        nodes_ft: grid shape + (3,); the other arrays: grid shape. `plane`: the nodes are in
        the mast-angle-0 plane and turn with the mast.
        """
        nodes = np.asarray(nodes_ft, dtype=np.float32).reshape(-1, 3)
        inside = np.asarray(inside, dtype=bool).reshape(-1)
        reached = np.asarray(reached, dtype=bool).reshape(-1) & inside
        unreached = inside & ~reached
        self._node_values = {
            "error": np.asarray(error_ft, dtype=float).reshape(-1)[reached],
            "penalty": np.asarray(penalty, dtype=float).reshape(-1)[reached],
        }
        self._plane_table = plane
        scene = self._server.scene
        for handle in (self._nodes, self._unreached):
            if handle is not None:
                handle.remove()
        self._nodes = scene.add_point_cloud(
            f"{NODES_ROOT}/reached",
            nodes[reached],
            colors=self._node_colors(),
            point_size=0.2,
            point_shape="circle",
            precision="float32",
        )
        self._unreached = scene.add_point_cloud(
            f"{NODES_ROOT}/unreached",
            nodes[unreached] if unreached.any() else np.zeros((0, 3), np.float32),
            colors=_palette.UNREACHED,
            point_size=0.4,
            point_shape="diamond",
            precision="float32",
        )
        if not plane:
            self._set_mast(0.0, force=True)

    def set_node_coloring(self, coloring: NodeColoring) -> None:
        """Colour the reached nodes by TCP error or by penalty."""
        if coloring == self._coloring:
            return
        self._coloring = coloring
        if self._nodes is not None:
            self._nodes.colors = self._node_colors()

    @property
    def node_coloring(self) -> NodeColoring:
        return self._coloring

    def set_nodes_visible(self, visible: bool) -> None:
        self._nodes_frame.visible = visible

    def _node_colors(self) -> np.ndarray:
        values = self._node_values.get(self._coloring, np.zeros(0))
        if values.size == 0:
            return np.zeros((0, 3), np.uint8)
        return node_colors(values, self._coloring)

    def _set_mast(self, mast_rad: float, *, force: bool = False) -> None:
        # A plane table's nodes are drawn in the plane the mast currently points at.
        if not force and abs(mast_rad - self._mast_rad) < 1e-6:
            return
        self._mast_rad = mast_rad
        self._nodes_frame.wxyz = (math.cos(mast_rad / 2), 0.0, 0.0, math.sin(mast_rad / 2))


def node_colors(values: np.ndarray, coloring: NodeColoring) -> np.ndarray:
    """Colours (N, 3) uint8 for node `values`: TCP error in feet, or penalty.

    Error: 0 to 0.1 ft (1.2 in) on the ramp, larger errors saturate. Penalty: 0 to its
    95th percentile, so a few outliers do not wash the map out.
    """
    values = np.asarray(values, dtype=float)
    if coloring == "error":
        return _palette.ramp_colors(values, low=0.0, high=0.1)
    finite = values[np.isfinite(values)]
    high = float(np.percentile(finite, 95)) if finite.size else 1.0
    return _palette.ramp_colors(values, low=0.0, high=high if high > 0 else 1.0)
