"""The read-outs in a real Chromium when the target lies beyond the table's trained cells.

One `emma serve` on the default table and one page, signed in, watching (nobody holds
control, so the REST API commands): a target 0.6 ft beyond the reached cells by the mast
is taken as it is and the page says how far beyond; a target inside says nothing.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from _viser_page import open_station

pytestmark = [pytest.mark.browser, pytest.mark.slow]

PHI = 1.1  # any azimuth: the default table is a plane table


def _world(r_ft: float, z_ft: float) -> dict[str, float]:
    return {"x_ft": r_ft * math.cos(PHI), "y_ft": r_ft * math.sin(PHI), "z_ft": z_ft}


def test_a_target_beyond_the_trained_cells_shows_in_the_read_outs(
    station_server: Any, browser_context: Any
) -> None:
    page = open_station(browser_context, station_server.ui)
    http = station_server.http
    assert http.put("/api/v1/mode", json={"mode": "robotic"}).status_code == 200
    beyond = _world(16.4, 14.89)
    response = http.put("/api/v1/target", json=beyond)
    assert response.status_code == 200, response.text
    state = station_server.wait_state(
        lambda s: s["target_ft"] is not None, timeout_s=20, what="the target"
    )
    assert abs(state["target_ft"]["z_ft"] - 14.89) < 1e-6  # taken as it is, not snapped
    reach = page.get_by_text("Reach: 0.60 ft beyond the table's trained cells")
    reach.wait_for(timeout=30_000)
    assert "expect more joint motion per inch" in reach.inner_text()
    # Inside the reached cells: no such row.
    assert http.put("/api/v1/target", json=_world(25.0, 12.0)).status_code == 200
    reach.wait_for(state="hidden", timeout=30_000)
    assert http.put("/api/v1/mode", json={"mode": "stopped"}).status_code == 200
