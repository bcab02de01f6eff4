"""Build worlds/example-waste.stl (python worlds/make_example_waste.py): a sloped, lumpy
scan would give it (triangles, feet, world frame)."""

from pathlib import Path

import numpy as np
import trimesh

rng = np.random.default_rng(7)
step = 1.5
axis = np.arange(-39.0, 39.0 + 1e-9, step)
X, Y = np.meshgrid(axis, axis)
Z = 3.5 + 0.05 * X - 0.02 * Y  # sloped: 1.6 ft .. 5.4 ft across the floor
for _ in range(9):  # lumps (mounds of settled sludge)
    cx, cy = rng.uniform(-30, 30, 2)
    r = rng.uniform(3, 8)
    h = rng.uniform(0.5, 2.0)
    Z += h * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * r * r))
Z += rng.normal(0, 0.05, Z.shape)  # scan noise
Z = np.clip(Z, 0.3, None)
ny, nx = Z.shape
vertices = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
idx = np.arange(ny * nx).reshape(ny, nx)
a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
faces = np.concatenate(
    [np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)]
)
mesh = trimesh.Trimesh(vertices, faces, process=False)
mesh.export(Path(__file__).with_name("example-waste.stl"))
print(len(faces), Z.min(), Z.max())
