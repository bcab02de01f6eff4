"""Inverse kinematics read from a trained table (SPEC section 6).

- `table_ik`: `TableIK`: the cell of a point, bilinear interpolation of its nodes with the
  mast rotation carrying the plane round the tank, refinement, the edge layer that serves
  points between the reached nodes and the tank, and the nearest reachable point.
- `_ik_kernels`: its compiled loops.

Start reading at `TableIK.solve`.
"""

from emma.ik.table_ik import IKResult, TableIK

__all__ = ["IKResult", "TableIK"]
