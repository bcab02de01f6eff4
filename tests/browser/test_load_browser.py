"""Liveness judged fairly, in a real Chromium: with the station's own operator timeout
(not the longer one the other browser tests use) and another program's CPU-bound process
on the same two cores, a joint step keeps control and the arm gets there."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from typing import Any

import pytest
from _browser_station import StationServer, serve, signed_in
from _viser_page import click_group, open_station, select

from app.settings import Settings

pytestmark = [pytest.mark.browser, pytest.mark.slow]


@pytest.fixture(scope="module")
def default_timeout_server() -> Iterator[StationServer]:
    default = Settings.model_fields["operator_timeout_s"].default
    with serve(operator_timeout_s=default) as server:
        yield server


def test_a_joint_step_beside_a_busy_program_keeps_control(
    playwright_driver: Any, default_timeout_server: StationServer
) -> None:
    server = default_timeout_server
    busy = "while True:\n    sum(i * i for i in range(1000))\n"  # another program, CPU-bound
    neighbour = subprocess.Popen([sys.executable, "-c", busy])
    try:
        _step_keeps_control(playwright_driver, server)
    finally:
        neighbour.kill()
        neighbour.wait()


def _step_keeps_control(playwright_driver: Any, server: StationServer) -> None:
    with signed_in(playwright_driver, server) as context:
        page = open_station(context, server.ui)
        page.get_by_role("button", name="Take control").click()
        page.get_by_text("You hold control.").wait_for(timeout=30_000)
        holder = server.wait_state(
            lambda s: s["operator"] is not None, timeout_s=20, what="control taken"
        )["operator"]
        select(page, "Mode", "teleop")
        server.wait_state(lambda s: s["mode"] == "teleop", timeout_s=30, what="teleop mode")
        select(page, "Joint step", "5 deg")
        start = server.state()["joint_targets_deg"]["stage1_pitch"]
        click_group(page, "stage1_pitch step", "+" if start < 40.0 else "-")
        goal = start + (5.0 if start < 40.0 else -5.0)
        # The step moves the arm for about 1.5 s (4 deg/s): the page, drawn by software,
        # answers the probe late while the scene changes, and the station itself runs late
        # beside the busy program; neither may cost the operator control.
        state = server.wait_state(
            lambda s: abs(s["angles_deg"][1] - goal) < 0.05 and s["at_rest"],
            timeout_s=60,
            what="stage1_pitch reaching the step",
        )
        assert state["operator"] == holder, state["stop_reasons"]
        assert not any("operator lost" in r for r in state["stop_reasons"])
        assert state["mode"] == "teleop"
