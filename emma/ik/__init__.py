"""Inverse kinematics read from a trained table (SPEC section 6).

- `table_ik`: `TableIK`: the cell of a point, bilinear interpolation of its nodes with the
  mast rotation carrying the plane round the tank, refinement, every answer checked.
- `beyond`: answers beyond the reached cells: the edge layer that serves points between
  the reached nodes and the tank, and the continuation out to a target or the nearest
  point a legal arm reaches.
- `region`: the reached region: grid coordinates, cells, seams, the nearest point.
- `numpy_path`: the solve in numpy when numba is off.
- `answers`: `IKResult`, the reasons and cell notes, the defaults.
- `cells` (the cells' corners and reached regions), `nearest` (the nearest point of the
  reached region), `layer_cache` (edge layers kept on disk between processes), `_numpy`
  (the steps when numba is off) and `_ik_kernels` (the compiled loops).

Start reading at `TableIK.solve`.
"""

from emma.ik.table_ik import IKResult, TableIK

__all__ = ["IKResult", "TableIK"]
