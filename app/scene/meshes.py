"""Geometry of the scene, built with trimesh: arm links, couplings, tank, dome, riser, and
the tank's contents (objects, the waste surface).

Every builder returns a `trimesh.Trimesh` in feet. Link meshes are in the link's own frame
(`Model.link_frames`): origin at the link's start, the link along local +z.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from app.scene.palette import ramp_colors
from emma.arm.spec import ArmConfig
from emma.arm.tank import Box, Obstacle, TankConfig, WasteSurface

# Links with a hinge (pure pitch) at their start: the three stages. Links 4-9 start at a
# two-axis coupling (pitch and yaw); link 10 (wrist) at the roll-pitch wrist joint.
_HINGE_LINKS = (1, 2, 3)
_COUPLING_LINKS = (4, 5, 6, 7, 8, 9)
_WRIST_LINK = 10


def link_body(length_ft: float, radius_ft: float) -> trimesh.Trimesh:
    """A capsule from z = 0 to z = length (its round ends overlap the neighbours)."""
    body = trimesh.creation.capsule(height=length_ft, radius=radius_ft, count=[12, 16])
    body.apply_translation((0.0, 0.0, length_ft / 2.0))
    return body


def hinge_pin(radius_ft: float) -> trimesh.Trimesh:
    """A pin across the link's start along local y: the pitch axis of a stage hinge."""
    pin = trimesh.creation.cylinder(radius=0.55 * radius_ft, height=2.6 * radius_ft, sections=16)
    pin.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, (1, 0, 0)))
    return pin


def coupling_collar(radius_ft: float) -> trimesh.Trimesh:
    """A collar round the link's start: a two-axis (pitch, yaw) coupling."""
    return trimesh.creation.torus(
        major_radius=1.05 * radius_ft,
        minor_radius=0.3 * radius_ft,
        major_sections=24,
        minor_sections=8,
    )


def joint_mesh(link: int, radius_ft: float) -> trimesh.Trimesh | None:
    """The visible joint at the start of link `link` (0..11), or None (the mast)."""
    if link in _HINGE_LINKS:
        return hinge_pin(radius_ft)
    if link in _COUPLING_LINKS or link == _WRIST_LINK:
        return coupling_collar(radius_ft)
    return None


def arm_link_meshes(arm: ArmConfig) -> list[trimesh.Trimesh]:
    """The 12 link bodies, mast first."""
    return [
        link_body(length, radius)
        for length, radius in zip(arm.link_lengths_ft, arm.link_radii_ft, strict=True)
    ]


def tank_wall(tank: TankConfig) -> trimesh.Trimesh:
    """The open cylindrical wall, floor to the wall top."""
    wall = trimesh.creation.cylinder(
        radius=tank.radius_ft, height=tank.wall_height_ft, sections=96, cap=False
    )
    wall.apply_translation((0.0, 0.0, tank.wall_height_ft / 2.0))
    return wall


def tank_floor(tank: TankConfig) -> trimesh.Trimesh:
    """A thin disc under z = 0."""
    floor = trimesh.creation.cylinder(radius=tank.radius_ft, height=0.2, sections=96)
    floor.apply_translation((0.0, 0.0, -0.1))
    return floor


def riser(tank: TankConfig) -> trimesh.Trimesh:
    """The riser pipe from just under the dome apex to the riser top."""
    bottom = tank.dome_apex_ft - 0.5
    height = tank.riser_top_ft - bottom
    pipe = trimesh.creation.annulus(
        r_min=0.85 * tank.riser_radius_ft, r_max=tank.riser_radius_ft, height=height, sections=32
    )
    pipe.apply_translation((0.0, 0.0, bottom + height / 2.0))
    return pipe


def dome_outline(
    tank: TankConfig, *, meridians: int = 12, rings: int = 4, points: int = 12
) -> np.ndarray:
    """Line segments tracing the dome: meridians and horizontal rings, `(S, 2, 3)` ft.

    Also the wall's top and bottom circles, so the tank reads as a volume.
    """
    center_z = tank.dome_center_z_ft
    dome_r = tank.dome_radius_ft
    # Polar angle (from the sphere's top) where the dome meets the wall.
    theta_edge = math.asin(min(1.0, tank.radius_ft / dome_r))
    segments: list[np.ndarray] = []

    def circle(radius: float, z: float, n: int = 4 * points) -> None:
        a = np.linspace(0.0, 2.0 * math.pi, n + 1)
        pts = np.stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z)], axis=-1)
        segments.append(np.stack([pts[:-1], pts[1:]], axis=1))

    theta = np.linspace(0.0, theta_edge, points)
    for k in range(meridians):
        phi = 2.0 * math.pi * k / meridians
        r = dome_r * np.sin(theta)
        pts = np.stack(
            [r * math.cos(phi), r * math.sin(phi), center_z + dome_r * np.cos(theta)], axis=-1
        )
        segments.append(np.stack([pts[:-1], pts[1:]], axis=1))
    for j in range(1, rings + 1):
        t = theta_edge * j / rings
        circle(dome_r * math.sin(t), center_z + dome_r * math.cos(t))
    circle(tank.radius_ft, 0.0)
    return np.concatenate(segments, axis=0)


def object_mesh(obstacle: Obstacle) -> trimesh.Trimesh:
    """A solid for one object of the tank's contents (world frame, feet)."""
    if isinstance(obstacle, Box):
        turn = trimesh.transformations.rotation_matrix(math.radians(obstacle.yaw_deg), (0, 0, 1))
        turn[:3, 3] = obstacle.center_ft
        return trimesh.creation.box(extents=obstacle.size_ft, transform=turn)
    return trimesh.creation.cylinder(
        radius=obstacle.radius_ft, segment=(obstacle.start_ft, obstacle.end_ft), sections=32
    )


def waste_mesh(waste: WasteSurface, tank: TankConfig) -> trimesh.Trimesh:
    """The waste surface inside the tank's wall, coloured by height (low blue, high red)."""
    ny, nx = waste.shape
    x0, y0 = waste.origin_ft
    xs = x0 + np.arange(nx) * waste.spacing_ft
    ys = y0 + np.arange(ny) * waste.spacing_ft
    X, Y = np.meshgrid(xs, ys)
    # Nodes outside the wall are pulled onto it, so the surface ends at the wall.
    radial = np.hypot(X, Y)
    scale = np.where(radial > tank.radius_ft, tank.radius_ft / np.maximum(radial, 1e-9), 1.0)
    Xc, Yc = X * scale, Y * scale
    Z = waste.height_at(Xc, Yc)
    vertices = np.column_stack([Xc.ravel(), Yc.ravel(), Z.ravel()])
    index = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = index[:-1, :-1], index[:-1, 1:], index[1:, :-1], index[1:, 1:]
    faces = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3)
    inside = (np.hypot(X, Y) <= tank.radius_ft + waste.spacing_ft).ravel()
    faces = faces[inside[faces].all(axis=1)]
    colors = ramp_colors(
        Z.ravel(), low=float(Z.min()), high=max(float(Z.max()), float(Z.min()) + 1e-6)
    )
    rgba = np.column_stack([colors, np.full(len(colors), 255)]).astype(np.uint8)
    return trimesh.Trimesh(vertices, faces, vertex_colors=rgba, process=False)
