"""What a change of the tank's contents does to a trained table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from emma.arm.model import Model
from emma.tables.grid import inside_tank


@dataclass(frozen=True)
class TableImpact:
    """What a world change does to a table: its reached nodes whose configuration is no
    longer legal (an arm link too near the new contents) or whose target is now inside
    the contents' keep-out, out of the nodes it reaches."""

    invalidated: int
    reached: int
    nodes: np.ndarray
    """Flat grid indices of the invalidated nodes, sorted."""

    def describe(self) -> dict[str, Any]:
        share = self.invalidated / self.reached if self.reached else 0.0
        return {
            "nodes_invalidated": self.invalidated,
            "nodes_reached": self.reached,
            "share": share,
        }


def table_impact(table: Any, model: Model) -> TableImpact:
    """The reached nodes of `table` (an `emma.tables.table.Table`) that `model`'s contents make
    unusable: an illegal configuration, or a target the TCP can no longer keep its margin
    from (see `emma.tables.grid.inside_tank`)."""
    reached = np.asarray(table.reached).reshape(-1)
    index = np.flatnonzero(reached)
    q = np.asarray(table.q).reshape(-1, table.q.shape[-1])[index]
    targets = np.asarray(table.grid.nodes).reshape(-1, 3)[index]
    if table.grid.kind == "plane":
        bad = ~model.is_legal(q)
    else:
        bad = ~model.is_legal(q) | ~inside_tank(model, targets)
    return TableImpact(int(bad.sum()), int(index.size), index[bad])
