"""A `StationView` for the panel and view tests: an arm at zero, nothing limited."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.ui._view import StationView


def make_view(**changes: Any) -> StationView:
    """A stopped arm at zero, nobody holding control, the default table; `changes` win."""
    fields: dict[str, Any] = dict(
        mode="stopped",
        q_rad=np.zeros(20),
        q11_deg=np.zeros(11),
        tcp_ft=np.zeros(3),
        target_ft=None,
        tcp_to_target_ft=None,
        ik_error_ft=None,
        speed_scale=1.0,
        estopped=False,
        stopped_by=(),
        limits=(),
        fault=None,
        holder=None,
        table_name="default",
    )
    fields.update(changes)
    return StationView(**fields)
