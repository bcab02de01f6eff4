"""The nearest point of the reached region: its boundary pieces and the search over them."""

from __future__ import annotations

from typing import Any

import numpy as np

from emma.arm import _kernels
from emma.errors import ConfigurationError
from emma.ik import _ik_kernels
from emma.ik.cells import _Cells

_NEAREST_INDEX: dict[int, tuple[_Cells, Any, float]] = {}
"""Per table's cells (by identity): its k-d tree and the largest piece's half-extent."""

_BRUTE_FORCE_PIECES = 4096
"""Up to this many boundary pieces (a plane table's), measuring them all is faster."""

_NEAREST_PIECES = (64, 512, 4096)
"""Pieces measured per point with the k-d tree: 64, then more where 64 cannot be sure,
then all of them."""


def _primitive_index(cells: _Cells) -> tuple[Any, float]:
    """A k-d tree over the centres of the reached region's boundary pieces (segments, then
    boxes) and the largest half-extent of one piece (cached per table)."""
    entry = _NEAREST_INDEX.get(id(cells))
    if entry is not None and entry[0] is cells:
        return entry[1], entry[2]
    from scipy.spatial import cKDTree

    pieces = [p for p in (cells.segments, cells.boxes) if len(p)]
    ends = np.concatenate(pieces) if pieces else np.zeros((1, 2, cells.axes.shape[0]))
    centres = ends.mean(axis=1)
    half = float(np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1).max() / 2.0)
    tree = cKDTree(centres)
    if len(_NEAREST_INDEX) > 16:
        _NEAREST_INDEX.clear()
    _NEAREST_INDEX[id(cells)] = (cells, tree, half)
    return tree, half


def _nearest_on_pieces(p: np.ndarray, segments: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Nearest point to each of p `(M, d)` on the given segments `(S, 2, d)` and boxes
    (corner to corner), measuring every piece for every point."""
    if _kernels.AVAILABLE:
        out = np.empty_like(p)
        _ik_kernels.nearest_on_pieces_kernel(_kernel_input(p), segments, boxes, out)
        return out
    pieces = np.concatenate([segments, boxes])
    is_segment = np.arange(len(pieces)) < len(segments)
    out = np.empty_like(p)
    chunk = max(1, 2_000_000 // max(len(pieces), 1))
    for start in range(0, len(p), chunk):
        q = p[start : start + chunk]
        shape = (len(q), *pieces.shape)
        out[start : start + chunk] = _nearest_of(
            q, np.broadcast_to(pieces, shape), np.broadcast_to(is_segment, shape[:2])
        )
    return out


def _nearest_in_grid(cells: _Cells, coords: np.ndarray) -> np.ndarray:
    """Nearest point of the reached region to each point `(M, d)` (grid coordinates).

    Exact: a k-d tree over the pieces' centres bounds the search. The piece with the
    nearest centre (at d0) has a point within d0 + h (h: the largest half-extent of a
    piece), so the nearest piece has its centre within d0 + 2h: the 64 pieces with the
    nearest centres are measured, then 512 and 4096, then all of them, for a point where a
    piece left out could still have its centre that near. Repeated points are solved once.
    """
    if not len(cells.segments) and not len(cells.boxes):
        raise ConfigurationError("the table has no reached node: nothing is reachable")
    if len(cells.segments) + len(cells.boxes) <= _BRUTE_FORCE_PIECES:
        return _nearest_on_pieces(coords, cells.segments, cells.boxes)
    unique, inverse = np.unique(coords, axis=0, return_inverse=True)
    if len(unique) < len(coords):
        return _nearest_in_grid(cells, unique)[inverse.reshape(-1)]
    tree, half = _primitive_index(cells)
    pieces = np.concatenate([p for p in (cells.segments, cells.boxes) if len(p)])
    out = np.empty_like(coords)
    todo = np.arange(len(coords))
    for k in _NEAREST_PIECES:
        k = min(k, tree.n)
        distance, index = tree.query(coords[todo], k=k)
        distance, index = distance.reshape(len(todo), k), index.reshape(len(todo), k)
        out[todo] = _nearest_of(coords[todo], pieces[index], index < len(cells.segments))
        if k == tree.n:
            return out
        # Exact where every piece left out has its centre beyond d0 + 2h.
        todo = todo[distance[:, -1] < distance[:, 0] + 2.0 * half + 1e-9]
        if not len(todo):
            return out
    out[todo] = _nearest_on_pieces(coords[todo], cells.segments, cells.boxes)
    return out


def _nearest_of(coords: np.ndarray, ends: np.ndarray, is_segment: np.ndarray) -> np.ndarray:
    """Nearest point to each point `(M, d)` on its own pieces `(M, k, 2, d)`: segments
    where is_segment `(M, k)`, else boxes (corner to corner)."""
    a, b = ends[:, :, 0], ends[:, :, 1]
    q = coords[:, None, :]
    ab = b - a
    length2 = np.einsum("...i,...i", ab, ab)
    t = np.clip(np.einsum("...i,...i", q - a, ab) / np.where(length2 > 0, length2, 1.0), 0, 1)
    on_segment = a + t[..., None] * ab
    in_box = np.clip(q, np.minimum(a, b), np.maximum(a, b))
    candidate = np.where(is_segment[..., None], on_segment, in_box)
    distance2 = np.einsum("...i,...i", candidate - q, candidate - q)
    return candidate[np.arange(len(coords)), np.argmin(distance2, axis=1)]


def _kernel_input(array: np.ndarray) -> np.ndarray:
    """The array as the kernels are compiled for: C-contiguous and writable (numba types
    read-only arrays apart, which would compile every kernel a second time)."""
    if array.flags.c_contiguous and array.flags.writeable:
        return array
    return np.array(array)
