"""The table's cells: their corners, strides and reached regions, and the edge layer's sides."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from emma.arm.kinematics import wrap_angle
from emma.arm.model import Model
from emma.arm.spec import INDEPENDENT_OF_JOINT, N_POSITIONING
from emma.arm.symmetry import MAST, mirror
from emma.errors import ConfigurationError
from emma.tables.table import Table

# ------------------------------------------------------------------ cell geometry


def _directions(d: int) -> np.ndarray:
    """The directions {-1, 0, 1}^d without 0, `(3^d - 1, d)`."""
    return np.array([v for v in itertools.product((-1.0, 0.0, 1.0), repeat=d) if any(v)])


def _corner_unit(d: int) -> np.ndarray:
    """Offsets of the 2^d corners of the unit cell, `(2^d, d)`: corner k, axis a -> bit a."""
    return np.array([[(k >> a) & 1 for a in range(d)] for k in range(2**d)], dtype=np.float64)


def _support(d: int) -> np.ndarray:
    """Support function of the reached corners of every pattern, `(2^(2^d), 3^d - 1)`.

    Entry [pattern, k] = max over reached corners c of directions[k] . c; -inf when none.
    """
    corners = _corner_unit(d)
    dots = corners @ _directions(d).T  # (corners, D)
    h = np.full((2 ** (2**d), dots.shape[1]), -np.inf)
    for pattern in range(1, h.shape[0]):
        chosen = [k for k in range(2**d) if (pattern >> k) & 1]
        h[pattern] = dots[chosen].max(axis=0)
    return h


@dataclass(frozen=True, eq=False)
class _Cells:
    """The table laid out for interpolation (arrays read-only; see `emma.ik._ik_kernels`)."""

    axes: np.ndarray  # (d, L) node coordinates, padded with +inf
    axis_len: np.ndarray  # (d,)
    strides: np.ndarray  # (d, 2): cell stride, node stride
    corner_offsets: np.ndarray  # (2^d,)
    pattern: np.ndarray  # (cells,)
    hull_h: np.ndarray  # (patterns, D)
    directions: np.ndarray  # (D, d)
    node_q10: np.ndarray  # (nodes, 10)
    segments: np.ndarray  # (S, 2, d) boundary pieces for the nearest point (grid coords)
    boxes: np.ndarray  # (B, 2, d) lower, upper corners of full cells (volume tables)
    spread: np.ndarray  # (cells,) largest joint range over a cell's reached corners (rad)
    seam: np.ndarray  # (cells,) bool: spread beyond the seam bound
    branch: np.ndarray  # (cells, 2^d) per corner, the pattern of reached corners near it
    reached_pattern: np.ndarray  # (cells,) pattern without the edge layer's corners


def _c_strides(shape: tuple[int, ...]) -> np.ndarray:
    return np.array([math.prod(shape[a + 1 :]) for a in range(len(shape))], dtype=np.int64)


def _build_cells(
    table: Table, seam_rad: float, layer: tuple[np.ndarray, np.ndarray] | None = None
) -> _Cells:
    """The cells of `table`; with `layer` (q10 `(nodes, 10)` rad, filled `(nodes,)` bool),
    the edge layer's nodes count as reached corners with their configurations."""
    grid = table.grid
    shape = grid.shape
    d = grid.ndim
    if min(shape) < 2:
        raise ConfigurationError(
            f"table IK needs at least 2 nodes along every grid axis; the grid has shape {shape}"
        )
    cell_shape = tuple(n - 1 for n in shape)
    node_strides = _c_strides(shape)
    cell_strides = _c_strides(cell_shape)
    unit = _corner_unit(d).astype(np.int64)
    corner_offsets = unit @ node_strides
    reached = table.reached.reshape(-1)
    node_q10 = table.q10.reshape(-1, N_POSITIONING).copy()
    if grid.kind == "plane":
        node_q10[:, 0] = 0.0  # the mast is the azimuth; the edge layer's turns off it
    base = np.stack(np.meshgrid(*(np.arange(n) for n in cell_shape), indexing="ij"), axis=-1)
    base_node = (base.reshape(-1, d) @ node_strides)[:, None] + corner_offsets[None, :]
    bits = np.arange(2**d)
    reached_pattern = (reached[base_node].astype(np.int64) << bits).sum(axis=1)
    if layer is not None:
        node_q10[layer[1]] = layer[0][layer[1]]
        reached = reached | layer[1]
    corner_reached = reached[base_node]  # (cells, 2^d)
    pattern = (corner_reached.astype(np.int64) << bits).sum(axis=1)
    width = max(shape)
    axes = np.full((d, width), np.inf)
    for a, axis in enumerate(grid.axes):
        axes[a, : axis.size] = axis
    coordinates = grid.coordinates.reshape(-1, d)
    segments, boxes = _boundary(d, coordinates, base_node, corner_reached)
    corner_q = node_q10[base_node]  # (cells, 2^d, 10)
    # Largest difference of one joint between two reached corners (rad; a volume table's
    # mast the short way round, a plane table's 0 but where the edge layer turns it off
    # the plane), per pair of corners and over the cell.
    difference = corner_q[:, :, None, :] - corner_q[:, None, :, :]
    if grid.kind != "plane":
        difference[..., 0] = wrap_angle(difference[..., 0])
    pair_reached = corner_reached[:, None, :] & corner_reached[:, :, None]
    apart = np.where(pair_reached, np.abs(difference).max(axis=-1), 0.0)
    spread = apart.max(axis=(1, 2))
    # Per corner k of a cell, the reached corners within seam_rad of it: its branch.
    near = (apart <= seam_rad) & pair_reached
    branch = (near.astype(np.int64) << np.arange(2**d)).sum(axis=2)
    cells = _Cells(
        axes=axes,
        axis_len=np.array(shape, dtype=np.int64),
        strides=np.stack([cell_strides, node_strides], axis=1),
        corner_offsets=corner_offsets,
        pattern=pattern,
        hull_h=_support(d),
        directions=_directions(d),
        node_q10=node_q10,
        segments=segments,
        boxes=boxes,
        spread=spread,
        seam=spread > seam_rad,
        branch=branch,
        reached_pattern=reached_pattern,
    )
    for value in vars(cells).values():
        value.flags.writeable = False
    return cells


def _one_side(
    model: Model,
    q10: np.ndarray,
    layer: np.ndarray,
    filled: np.ndarray,
    faces: np.ndarray,
    shape: tuple[int, ...],
) -> None:
    """Put each connected piece of a plane table's edge layer on one side of the plane (in
    place).

    Past the in-plane reach the arm leaves the plane to either side, with the mast and the
    yaws (the mirror twins of `emma.arm.symmetry` reach the same node in the plane). The
    continuation that fills a node keeps the side its start leans to, so neighbouring
    layer nodes can land on opposite sides; a cell between them then interpolates the mast
    back through the plane, where the target is out of reach, and its answers fall to the
    continuation, with jumps. So per piece of face-connected layer nodes, both sides are
    weighed: each node on the other side is mirrored (where the twin is legal), and of the
    two and the piece as built, the one whose faces (within the piece and to reached
    nodes) differ least, summed over the largest joint difference per face, is kept (the
    first of equals: as built, positive, negative).

    q10 `(nodes, 10)` rad (mast off the plane), layer and filled `(nodes,)` bool, faces
    `(nodes, 2d)`: each node's face neighbours, -1 where none, shape: the grid's.
    """
    from scipy.ndimage import label

    pieces, count = label(layer.reshape(shape))  # face-connected (scipy's default)
    pieces = pieces.reshape(-1)
    for piece in range(1, count + 1):
        nodes = np.flatnonzero(pieces == piece)
        twin = mirror(q10[nodes])
        legal = model.is_legal(expand_q10(twin))
        near = faces[nodes]
        known = (near >= 0) & filled[np.maximum(near, 0)]
        best: tuple[float, np.ndarray] | None = None
        for side in (0.0, 1.0, -1.0):  # as built, then each side
            chosen = q10.copy()
            flip = legal & (np.sign(q10[nodes, MAST]) == -side) & (side != 0.0)
            chosen[nodes[flip]] = twin[flip]
            apart = np.abs(chosen[nodes][:, None, :] - chosen[np.maximum(near, 0)]).max(axis=-1)
            cost = float(np.where(known, apart, 0.0).sum())
            if best is None or cost < best[0]:
                best = (cost, chosen[nodes])
        assert best is not None
        q10[nodes] = best[1]


def _cell_args(c: _Cells) -> tuple[np.ndarray, ...]:
    """The cells bundle of the kernels (see `emma.ik._ik_kernels`)."""
    return (
        c.axes,
        c.axis_len,
        c.strides,
        c.corner_offsets,
        c.pattern,
        c.hull_h,
        c.directions,
        c.node_q10,
        c.seam,
        c.branch,
        c.reached_pattern,
    )


# Corners of the unit square in cyclic order (corner index k: bit 0 = axis 0, bit 1 = axis 1).
_SQUARE_CYCLE = (0, 1, 3, 2)


def _boundary(
    d: int, coordinates: np.ndarray, corner_node: np.ndarray, corner_reached: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pieces whose union holds the boundary of the reached region (grid coordinates).

    Plane grids: the edges of every cell's hull of reached corners that no other hull
    shares, plus the hulls that are only a segment or a point: exact. Volume grids: the
    boxes of full cells and the reached grid edges and nodes (the faces of partial hulls
    are left out, so a nearest point may lie a little farther than the true one).
    """
    counts: dict[tuple[int, int], int] = {}
    lone: set[tuple[int, int]] = set()
    boxes: list[tuple[int, int]] = []
    for cell in range(corner_node.shape[0]):
        reached = corner_reached[cell]
        nodes = corner_node[cell]
        if d == 2:
            ring = [int(nodes[k]) for k in _SQUARE_CYCLE if reached[k]]
            if len(ring) >= 3:
                for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
                    key = (min(a, b), max(a, b))
                    counts[key] = counts.get(key, 0) + 1
            elif len(ring) == 2:
                lone.add((min(ring), max(ring)))
            elif len(ring) == 1:
                lone.add((ring[0], ring[0]))
            continue
        if reached.all():
            boxes.append((int(nodes[0]), int(nodes[-1])))
            continue
        for k in range(2**d):
            if not reached[k]:
                continue
            lone.add((int(nodes[k]), int(nodes[k])))
            for a in range(d):
                other = k | (1 << a)
                if other != k and reached[other]:
                    lone.add((int(nodes[k]), int(nodes[other])))
    keep = [key for key, count in counts.items() if count == 1]
    keep += [key for key in lone if key not in counts]
    pairs = np.array(sorted(keep), dtype=np.int64).reshape(-1, 2)
    segments = coordinates[pairs]
    box_pairs = np.array(boxes, dtype=np.int64).reshape(-1, 2)
    return np.ascontiguousarray(segments), np.ascontiguousarray(coordinates[box_pairs])


# ------------------------------------------------------------------ the solver

_EXPAND = np.array([min(i, N_POSITIONING) for i in INDEPENDENT_OF_JOINT], dtype=np.int64)


def expand_q10(q10: np.ndarray) -> np.ndarray:
    """10 positioning joints `(..., 10)` -> 20 joint angles `(..., 20)`, gripper closed."""
    padded = np.concatenate([q10, np.zeros((*q10.shape[:-1], 1))], axis=-1)
    return padded[..., _EXPAND]
