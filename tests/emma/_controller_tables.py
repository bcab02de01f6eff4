"""A coarse IK table trained by `emma.training.trainer` once per test session, for the controller.

The default grid's extent at 3 ft spacing (8 x 10 nodes), default settings: a few seconds.
"""

from __future__ import annotations

from functools import cache

from emma import default_model
from emma.ik.table_ik import TableIK
from emma.tables.grid import plane_grid
from emma.tables.table import Table
from emma.training.trainer import train


@cache
def coarse_table() -> Table:
    return train(default_model(), plane_grid((15.0, 36.0), (1.0, 29.0), 3.0), seed=0)


@cache
def coarse_ik() -> TableIK:
    return TableIK(default_model(), coarse_table())
