"""IK tables: the grid over the tank's cross-section and the table trained on it.

- `grid`: the nodes (plane, annulus or tank-wide), their neighbours and bounds.
- `table`: `Table`, one configuration per node with its reason and record; `.npz` files,
  checked on load (`load_table`).
- `plotting`: the figures of a table (its reasons, errors and neighbour steps).

Start reading at `grid.Grid`, then `table.Table` and `load_table`.
"""

from emma.tables.grid import Grid
from emma.tables.table import Table, load_table

__all__ = ["Grid", "Table", "load_table"]
