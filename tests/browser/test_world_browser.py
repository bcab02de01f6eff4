"""The Tank contents and Sweep folders in a real Chromium, on the example world.

One `emma serve --world worlds/example-tank.toml --table example-tank` and one browser
(signed in as the local admin): a sweep previewed, started, paused and stopped from the
panel; then a pipe moved from the panel, with the table impact told and the scene
redrawn. Screenshots go to tests/browser/screenshots/ (a copy of world-edit.png is in
static/screenshots/).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from _browser_station import REPO, StationServer, serve, signed_in
from _viser_page import button, click_group, element_id, open_station, select

pytestmark = [pytest.mark.browser, pytest.mark.slow]

WORLD = REPO / "worlds" / "example-tank.toml"


@pytest.fixture(scope="module")
def world_server() -> Iterator[StationServer]:
    # The example world's scene (its waste mesh, 10 000 table nodes) stalls a page drawn by
    # software WebGL for several seconds at a time: a longer watchdog than the 5 s of the
    # other browser tests (the watchdog itself is tested on a fake clock). A sweep planned
    # beside the suite's other stations and Chromium, on a cold numba cache, has taken over
    # the 10 s command timeout (the timeout's own behaviour: tests/app/control/test_timeouts.py).
    with serve(
        "--world", str(WORLD), "--table", "example-tank", operator_timeout_s=10.0,
        command_timeout_s=60.0,
    ) as server:  # fmt: skip
        yield server


@pytest.fixture(scope="module")
def page(playwright_driver: Any, world_server: StationServer) -> Iterator[Any]:
    with signed_in(playwright_driver, world_server) as context:
        yield open_station(context, world_server.ui)


def _shot(page: Any, name: str) -> None:
    from test_ui_browser import SCREENSHOTS

    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / f"{name}.png"))


def _has_node(page: Any, name: str) -> bool:
    return bool(page.evaluate("(n) => !!window.__viserMutable.nodeRefFromName[n]", name))


def _hold_control(page: Any, server: StationServer) -> None:
    """This page holds control (taken if it does not)."""
    take = button(page, "Take control")
    if take.is_visible():
        take.click()
    page.get_by_text("You hold control.").first.wait_for(timeout=30_000)
    server.wait_state(lambda s: s["operator"] is not None, timeout_s=20, what="control")


def _task(state: dict[str, Any]) -> str | None:
    return None if state["task"] is None else state["task"]["status"]


def test_a_sweep_is_previewed_started_paused_and_stopped_from_the_panel(page, world_server):
    page.get_by_text("Workspace", exact=True).click()
    page.get_by_text("Show grid nodes", exact=True).click()  # lighter frames
    _hold_control(page, world_server)
    select(page, "Mode", "robotic")
    world_server.wait_state(lambda s: s["mode"] == "robotic", timeout_s=20, what="robotic")
    page.get_by_text("Sweep", exact=True).click()
    button(page, "Preview sweep").click()
    page.get_by_text("lines,", exact=False).wait_for(timeout=60_000)
    text = page.locator("p", has_text="lines,").first.inner_text()
    assert "min under the limits" in text and "coverage" in text and "straight down" in text
    page.wait_for_function(
        "() => !!window.__viserMutable.nodeRefFromName['/edit/sweep']", timeout=60_000
    )
    _shot(page, "sweep-preview")
    button(page, "Start sweep").click()
    world_server.wait_state(
        lambda s: _task(s) in ("approaching", "running"), timeout_s=60, what="the sweep"
    )
    click_group(page, "Task", "Pause")
    world_server.wait_state(
        lambda s: _task(s) == "paused" and s["at_rest"], timeout_s=60, what="the pause"
    )
    page.get_by_text("Sweep paused", exact=False).first.wait_for(timeout=20_000)
    click_group(page, "Task", "Resume")
    world_server.wait_state(lambda s: _task(s) != "paused", timeout_s=30, what="the resume")
    click_group(page, "Task", "Stop sweep")
    state = world_server.wait_state(
        lambda s: _task(s) == "ended" and s["at_rest"], timeout_s=60, what="the stop"
    )
    assert state["task"]["note"] == "cancelled" and state["mode"] == "robotic", state[
        "stop_reasons"
    ]


def test_an_engineer_moves_a_pipe_from_the_panel(page, world_server):
    _hold_control(page, world_server)  # whatever the test before left
    select(page, "Mode", "stopped")
    world_server.wait_state(
        lambda s: s["mode"] == "stopped" and s["at_rest"], timeout_s=60, what="rest"
    )
    before = world_server.http.get("/api/v1/world").json()["revision"]
    page.get_by_text("Tank contents", exact=True).click()
    page.get_by_text("transfer-pipe", exact=False).first.wait_for(timeout=20_000)
    select(page, "Object", "transfer-pipe")
    for label in ("Start (ft)", "End (ft)"):
        box = page.locator(f'[id="{element_id(page, label)}"]').locator("xpath=..")
        x = box.locator("input").first
        for _ in range(3):  # a re-render of the panel while typing can eat a key
            x.fill("-8")
            x.press("Enter")
            page.wait_for_timeout(300)
            if x.input_value() == "-8":
                break
        assert x.input_value() == "-8", x.input_value()
    page.wait_for_timeout(500)
    assert _has_node(page, "/edit/object")  # the translucent preview where it would go
    button(page, "Apply").click()
    page.get_by_text("transfer-pipe changed", exact=False).wait_for(timeout=30_000)
    world = world_server.http.get("/api/v1/world").json()
    pipe = next(o for o in world["objects"] if o["name"] == "transfer-pipe")
    assert (
        world["revision"] == before + 1
        and pipe["start_ft"][0] == -8.0
        and pipe["end_ft"][0] == -8.0
    )
    assert world["active_table_fits"] is False
    page.get_by_text("trained for another world", exact=False).first.wait_for(timeout=20_000)
    assert _has_node(page, "/world/transfer-pipe")
    _shot(page, "world-edit")
    audit = world_server.http.get("/api/v1/audit", params={"kind": "world"}).json()
    assert audit["records"][0]["outcome"] == "accepted" and audit["records"][0]["source"] == "ui"
