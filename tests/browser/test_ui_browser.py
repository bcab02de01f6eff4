"""The station's 3-D UI driven in a real Chromium, against `emma serve` on free ports.

The checks run in order on one server and one browser (software WebGL makes every step
cost seconds): connect, controls, control, teleop, a watcher tab, robotic, e-stop, the
operator's tab closing, a viewer's page, and an engineer's replay of a recording opened
from the Recordings folder in a new tab. Screenshots go to tests/browser/screenshots/ (not
tracked; the README shows a copy in static/screenshots/).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _browser_station import REPO
from _viser_page import (
    CONNECTED_JS,
    button,
    click_group,
    drag_gizmo_axis,
    element_id,
    is_disabled,
    node_pose,
    open_station,
    select,
    side_on_alignment,
    slider_info,
    sliders,
    type_slider,
    wait_node_moved,
    wait_slider_enabled,
)

from emma import INDEPENDENT_JOINT_NAMES, default_model

sys.path.insert(0, str(REPO / "tests" / "app" / "replay"))
from _recordings import record_session  # the replay tests' own recordings

pytestmark = [pytest.mark.browser, pytest.mark.slow]

SCREENSHOTS = Path(__file__).resolve().parent / "screenshots"
GIZMO_PX = 110.0


def _point(p: dict[str, float] | None) -> np.ndarray | None:
    return None if p is None else np.array([p["x_ft"], p["y_ft"], p["z_ft"]])


@pytest.fixture(scope="module")
def pages(station_server: Any, browser_context: Any) -> dict[str, Any]:
    """The tabs the checks share: "operator" first, "watcher" later."""
    return {"operator": open_station(browser_context, station_server.ui)}


def _shot(page: Any, name: str) -> None:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    # The panel back at its top, so the status banner is in the picture.
    page.evaluate(
        "() => document.querySelectorAll('*')"
        ".forEach(e => { if (e.scrollTop > 0) e.scrollTop = 0; })"
    )
    page.screenshot(path=str(SCREENSHOTS / f"{name}.png"))


def test_page_shows_mode_estop_and_one_slider_per_joint_with_its_limits(pages):
    page = pages["operator"]
    model = default_model()
    assert button(page, "E-STOP").is_visible()
    assert page.locator(f'[id="{element_id(page, "Mode")}"]').is_visible()
    lower = np.degrees(model.independent_lower)
    upper = np.degrees(model.independent_upper)
    found = sliders(page)
    for i, name in enumerate(INDEPENDENT_JOINT_NAMES):
        info = found[f"{name} (deg)"]
        assert info["min"] == pytest.approx(lower[i], abs=1e-3), name
        assert info["max"] == pytest.approx(upper[i], abs=1e-3), name
        # Nobody holds control yet: the sliders follow the arm, disabled.
        assert info["disabled"], name
    assert len([label for label in found if label.endswith("(deg)")]) == 11


def test_first_browser_takes_control(pages, station_server):
    page = pages["operator"]
    button(page, "Take control").click()
    page.get_by_text("You hold control.").wait_for(timeout=20_000)
    state = station_server.wait_state(
        lambda s: s["operator"] is not None, timeout_s=10, what="the browser taking control"
    )
    assert state["operator"].startswith("browser-")
    pages["operator_id"] = state["operator"]


def test_teleop_slider_moves_that_link_in_the_scene_and_in_the_state(pages, station_server):
    page = pages["operator"]
    select(page, "Mode", "teleop")
    station_server.wait_state(lambda s: s["mode"] == "teleop", timeout_s=10, what="teleop mode")
    page.wait_for_function(
        "() => document.querySelector('[data-emma-status=\"teleop\"]') !== null", timeout=20_000
    )
    label = "stage3_pitch (deg)"
    wait_slider_enabled(page, label)
    start_deg = station_server.state()["joint_targets_deg"]["stage3_pitch"]
    goal_deg = start_deg + 4.0 if start_deg < 40.0 else start_deg - 4.0
    # Stage 3's pitch turns link stage3 about its start and carries stage 4 along.
    before = node_pose(page, "/arm/stage4_seg1")
    assert before is not None
    type_slider(page, label, round(goal_deg, 1))
    wait_node_moved(page, "/arm/stage4_seg1", before, timeout_s=20)
    index = 3  # stage3_pitch among the 20 angles
    state = station_server.wait_state(
        lambda s: abs(s["angles_deg"][index] - goal_deg) < 0.2,
        timeout_s=30,
        what="stage3_pitch reaching the slider's value",
    )
    assert state["joint_targets_deg"]["stage3_pitch"] == pytest.approx(goal_deg, abs=0.06)
    # The browser shows the link where the state says it is.
    time.sleep(0.5)
    model = default_model()
    q = np.radians(station_server.state()["angles_deg"])
    expected = model.link_frames(q)[4, :3, 3]
    pose = node_pose(page, "/arm/stage4_seg1")
    assert pose is not None
    np.testing.assert_allclose(pose[0], expected, atol=0.05)
    _shot(page, "teleop")


def test_a_joint_step_moves_that_joint_by_exactly_the_step(pages, station_server):
    page = pages["operator"]
    start = station_server.state()["joint_targets_deg"]["stage2_pitch"]
    select(page, "Joint step", "1 deg")
    click_group(page, "stage2_pitch step", "+" if start < 40.0 else "-")
    goal = start + (1.0 if start < 40.0 else -1.0)
    state = station_server.wait_state(
        lambda s: abs(s["joint_targets_deg"]["stage2_pitch"] - goal) < 1e-6,
        timeout_s=20,
        what="stage2_pitch's target one step on",
    )
    assert state["joint_targets_deg"]["stage2_pitch"] == pytest.approx(goal, abs=1e-9)
    # The stepping tab's own slider and number box show the new target (not only a
    # watching tab's).
    slider = page.locator(f'[id="{element_id(page, "stage2_pitch (deg)")}"] [role=slider]')
    deadline = time.monotonic() + 20
    while abs(float(slider.get_attribute("aria-valuenow") or "nan") - goal) > 0.05:
        assert time.monotonic() < deadline, "the stepping tab's slider kept the old value"
        time.sleep(0.1)


def test_a_slider_slip_commands_nothing_beyond_the_bound(pages, station_server):
    page = pages["operator"]
    station_server.wait_state(lambda s: s["at_rest"], timeout_s=30, what="the arm at rest")
    before = station_server.state()["joint_targets_deg"]["mast_roll"]
    # A 60-pixel slip of the mast's thumb: about 90 degrees on this slider.
    thumb = page.locator(f'[id="{element_id(page, "mast_roll (deg)")}"] [role=slider]')
    box = thumb.bounding_box()
    assert box is not None
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 60, y, steps=3)
    page.mouse.up()
    page.get_by_text("Waits for Go:").wait_for(timeout=20_000)
    time.sleep(1.0)
    state = station_server.state()
    assert abs(state["joint_targets_deg"]["mast_roll"] - before) <= 10.0
    assert state["at_rest"]
    button(page, "Cancel").click()
    page.get_by_text("Waits for Go:").wait_for(state="hidden", timeout=20_000)
    assert abs(station_server.state()["joint_targets_deg"]["mast_roll"] - before) <= 10.0


def test_a_second_tab_watches_and_cannot_command(pages, station_server, browser_context):
    watcher = open_station(browser_context, station_server.ui)
    pages["watcher"] = watcher
    watcher.get_by_text("Watching.").wait_for(timeout=20_000)
    assert is_disabled(watcher, "Mode")
    assert slider_info(watcher, "stage1_pitch (deg)")["disabled"]
    assert not button(watcher, "Take control").is_visible()
    # Asking for control is a request: the holder's panel shows it, control stays there.
    button(watcher, "Ask for control").click()
    watcher.get_by_text("You asked").wait_for(timeout=20_000)
    pages["operator"].get_by_text("asks for control:").wait_for(timeout=20_000)
    assert is_disabled(watcher, "Mode")
    # The REST API is refused too while a browser holds control.
    response = station_server.http.put("/api/v1/mode", json={"mode": "stopped"})
    assert response.status_code == 409
    assert station_server.state()["operator"] == pages["operator_id"]
    assert station_server.state()["mode"] == "teleop"


def test_dragging_the_gizmo_in_robotic_mode_moves_the_arm_to_the_target(pages, station_server):
    page = pages["operator"]
    select(page, "Mode", "robotic")
    station_server.wait_state(lambda s: s["mode"] == "robotic", timeout_s=30, what="robotic")
    start = station_server.wait_state(
        lambda s: s["at_rest"], timeout_s=30, what="the arm coming to rest"
    )
    tcp0 = _point(start["tcp_ft"])
    # Up the z arrow a little: the gizmo sits on the TCP (after teleop too), so a short
    # drag is a short move, and it follows live. Close up, the gizmo is clear of the panel.
    click_group(page, "Camera", "Gripper close-up")
    page.wait_for_timeout(1500)
    assert tcp0 is not None

    def dragged(state: dict) -> bool:
        # The drag's updates reach the station one by one (late on a loaded machine): the
        # first may be a small step; the target ends well away from the TCP.
        target = _point(state["target_ft"])
        return target is not None and np.linalg.norm(target - tcp0) > 0.3

    try:
        # A drag that missed the gizmo (software WebGL still moving the camera on a loaded
        # machine: the gizmo not yet where it is drawn) moves nothing: drag again, twice.
        for attempt in range(3):
            drag_gizmo_axis(page, "/target", axis=2, gizmo_px=GIZMO_PX, drag_px=40.0, steps=2)
            last = attempt == 2
            try:
                state = station_server.wait_state(
                    dragged, timeout_s=20 if last else 8, what="the gizmo setting a target"
                )
                break
            except pytest.fail.Exception:
                if last:
                    raise
    finally:
        _shot(page, "robotic-drag")
    target = _point(state["target_ft"])
    assert target is not None and np.linalg.norm(target - tcp0) <= 3.0  # the confirm distance

    def planned_or_there(s: dict) -> bool:
        # On a loaded machine the drag's target may come late, and a short move may be
        # over by the time it is seen: a path under way, or the arm already at the drag's
        # last target (which a late update of the drag may have put back near the start).
        there = s["target_ft"] is not None and s["at_rest"] and s["path_length_ft"] is None
        there = there and np.linalg.norm(_point(s["tcp_ft"]) - _point(s["target_ft"])) < 0.05
        return s["path_length_ft"] is not None or there

    moving = station_server.wait_state(planned_or_there, timeout_s=10, what="a path planned")
    assert moving["target_ft"] is not None
    if moving["path_length_ft"] is not None:
        page.wait_for_function(
            "() => !!window.__viserMutable.nodeRefFromName['/path']", timeout=20_000
        )
        _shot(page, "robotic")
    # The drag may send more than one target: the arm goes to the last one.
    final = station_server.wait_state(
        lambda s: s["at_rest"] and s["path_length_ft"] is None and s["target_ft"] is not None,
        timeout_s=60,
        what="the TCP arriving at the target",
    )
    assert np.linalg.norm(_point(final["tcp_ft"]) - _point(final["target_ft"])) < 0.05


def test_a_far_drag_waits_for_go_and_cancel_leaves_the_arm_at_rest(pages, station_server):
    page = pages["operator"]
    before = station_server.wait_state(lambda s: s["at_rest"], timeout_s=30, what="rest")
    click_group(page, "Camera", "Side-on")
    page.wait_for_timeout(1500)
    drag_gizmo_axis(page, "/target", axis=2, gizmo_px=GIZMO_PX, drag_px=70.0, steps=2)
    page.get_by_text("Waits for Go:").wait_for(timeout=20_000)
    text = page.locator("p", has_text="Waits for Go:").first.inner_text()
    assert " ft " in text and "about" in text and "turns" in text
    page.wait_for_function("() => !!window.__viserMutable.nodeRefFromName['/path']", timeout=20_000)
    _shot(page, "preview")
    tcp = _point(before["tcp_ft"])

    def near(state: dict) -> bool:
        # At most the drag's first step went out live (under the confirm distance).
        target = _point(state["target_ft"])
        return target is None or float(np.linalg.norm(target - tcp)) < 3.0

    time.sleep(1.0)
    assert near(station_server.state())
    button(page, "Cancel").click()
    page.get_by_text("Waits for Go:").wait_for(state="hidden", timeout=20_000)
    state = station_server.wait_state(lambda s: s["at_rest"], timeout_s=30, what="rest")
    assert near(state) and float(np.linalg.norm(_point(state["tcp_ft"]) - tcp)) < 3.0


def _jog_ended(after_jog: int) -> Any:
    def ended(state: dict) -> bool:
        servo = state["servo"]
        return bool(servo and servo["jog"] > after_jog and servo["ended"] and state["at_rest"])

    return ended


def test_the_keyboard_jogs_the_gripper_while_a_key_is_held(pages, station_server):
    page = pages["operator"]
    start = station_server.wait_state(lambda s: s["at_rest"], timeout_s=30, what="rest")
    jogs = start["servo"]["jog"] if start["servo"] else 0
    page.locator("#emma-jog-keys").check()
    try:
        page.mouse.click(330, 60)  # into the 3-D view: the keys are the jog pad's now
        page.keyboard.down("KeyR")  # up
        page.wait_for_timeout(1500)
        state = station_server.state()
        assert state["servo"] is not None and state["servo"]["active"], "jogging while held"
        # A screenshot stalls the page (so can a loaded machine under software WebGL): the
        # dead-man may let go meanwhile, as it should, and the held key start a new jog.
        page.locator("#emma-jogpad").screenshot(path=str(SCREENSHOTS / "jog-pad.png"))
        page.keyboard.up("KeyR")
        state = station_server.wait_state(
            lambda s: _jog_ended(jogs)(s) and not s["servo"]["active"],
            timeout_s=30,
            what="the jog let go",
        )
        assert state["servo"]["ended"] == "let go" or "dead-man" in state["servo"]["ended"]
        moved = _point(state["tcp_commanded_ft"]) - _point(start["tcp_commanded_ft"])
        assert moved[2] > 0.1 and abs(moved[0]) < 0.01 and abs(moved[1]) < 0.01
        _shot(page, "jog")
    finally:
        page.locator("#emma-jog-keys").uncheck()


def test_a_gamepad_jogs_the_gripper_while_its_deadman_is_held(pages, station_server):
    page = pages["operator"]
    start = station_server.wait_state(lambda s: s["at_rest"], timeout_s=30, what="rest")
    jogs = start["servo"]["jog"]
    # A gamepad as the Gamepad API shows one: the left stick pushed forward (+x), the
    # dead-man (LB, button 4) not yet held.
    page.evaluate(
        """() => {
            const buttons = Array.from({length: 17}, () => ({pressed: false, value: 0}));
            window.testPad = {id: "Test gamepad", connected: true, axes: [0, -1, 0, 0], buttons};
            navigator.getGamepads = () => [window.testPad];
        }"""
    )
    page.get_by_text("gamepad: Test gamepad").wait_for(timeout=10_000)
    page.wait_for_timeout(1000)
    assert station_server.state()["servo"]["jog"] == jogs, "no dead-man, no jog"
    page.evaluate("() => { window.testPad.buttons[4] = {pressed: true, value: 1}; }")
    page.wait_for_timeout(1500)
    page.evaluate("() => { window.testPad.buttons[4] = {pressed: false, value: 0}; }")
    state = station_server.wait_state(_jog_ended(jogs), timeout_s=30, what="the jog let go")
    moved = _point(state["tcp_commanded_ft"]) - _point(start["tcp_commanded_ft"])
    assert moved[0] > 0.1 and abs(moved[1]) < 0.01 and abs(moved[2]) < 0.01
    page.evaluate("() => { navigator.getGamepads = () => []; }")


def test_the_side_on_view_sees_the_arm_square_at_any_mast_angle(pages, station_server):
    page = pages["operator"]
    for view in ("Overview", "Top", "Gripper close-up", "Side-on"):
        click_group(page, "Camera", view)
        page.wait_for_timeout(1500)
        _shot(page, "view-" + view.lower().replace(" ", "-"))
    assert side_on_alignment(page) > 0.98
    # The mast turns 20 degrees (a step at a time, each under the confirm angle): the
    # side-on camera turns with it.
    select(page, "Mode", "teleop")
    station_server.wait_state(lambda s: s["mode"] == "teleop", timeout_s=10, what="teleop")
    select(page, "Joint step", "5 deg")
    start = station_server.state()["joint_targets_deg"]["mast_roll"]
    for _ in range(4):
        click_group(page, "mast_roll step", "+")
        page.wait_for_timeout(300)
    station_server.wait_state(
        lambda s: abs(s["angles_deg"][0] - (start + 20.0)) < 0.05 and s["at_rest"],
        timeout_s=60,
        what="the mast turning 20 degrees",
    )
    page.wait_for_timeout(2000)
    assert side_on_alignment(page) > 0.98
    _shot(page, "view-side-on-turned")
    click_group(page, "Camera", "Overview")


def test_the_gripper_camera_shows_a_picture(pages, station_server):
    page = pages["operator"]
    page.get_by_text("Gripper camera", exact=True).click()
    page.wait_for_function(
        "() => Array.from(document.querySelectorAll('img')).some(i => i.naturalWidth === 240)",
        timeout=60_000,
    )
    page.get_by_text("Gripper camera", exact=True).click()  # off again: it costs frames


def test_estop_button_stops_the_arm_and_the_state_says_so(pages, station_server):
    page = pages["operator"]
    # Get the arm moving again in robotic mode, then stop it.
    select(page, "Mode", "robotic")
    station_server.wait_state(lambda s: s["mode"] == "robotic", timeout_s=30, what="robotic")
    state = station_server.wait_state(lambda s: s["at_rest"], timeout_s=30, what="rest")
    tcp = _point(state["tcp_ft"])
    assert tcp is not None
    # A 1-ft TCP step from the panel (a button, not a drag: the drag has its own test) keeps
    # the arm moving for seconds, time for the click.
    select(page, "TCP step", "1 ft")
    click_group(page, "z step", "-")
    station_server.wait_state(
        lambda s: (
            s["target_ft"] is not None
            and np.linalg.norm(_point(s["target_ft"]) - tcp) > 0.3
            and max(abs(v) for v in s["velocities_deg_s"]) > 0.05
        ),
        timeout_s=20,
        what="the arm moving to a new target",
    )
    button(page, "E-STOP").click()
    stopped = station_server.wait_state(
        lambda s: s["estop"] and s["mode"] == "stopped", timeout_s=10, what="the e-stop"
    )
    assert any("e-stop" in reason for reason in stopped["stop_reasons"])
    station_server.wait_state(lambda s: s["at_rest"], timeout_s=20, what="the arm at rest")
    page.get_by_text("E-STOP LATCHED").wait_for(timeout=20_000)
    color = page.evaluate(
        """() => { const o = window.__viserMutable.nodeRefFromName['/arm/stage1/body'];
            let c = null; o.traverse(m => { if (m.material && !c) c = m.material.color; });
            return c ? [c.r, c.g, c.b] : null; }"""
    )
    assert color is not None and color[0] > 0.6 and color[1] < 0.4, color
    _shot(page, "estop")


def test_a_frozen_operator_page_stops_the_moving_arm(pages, station_server):
    page = pages["operator"]
    # What this check needs, whatever ran before it: control held, no stop latched, teleop.
    if station_server.state()["operator"] is None:
        button(page, "Take control").click()
        page.get_by_text("You hold control.").wait_for(timeout=20_000)
    if station_server.state()["estop"]:
        button(page, "Reset stop").click()
        station_server.wait_state(lambda s: not s["estop"], timeout_s=10, what="the e-stop reset")
    select(page, "Mode", "teleop")
    station_server.wait_state(lambda s: s["mode"] == "teleop", timeout_s=10, what="teleop mode")
    station_server.wait_state(lambda s: s["at_rest"], timeout_s=30, what="the arm at rest")
    wait_slider_enabled(page, "mast_roll (deg)")
    start_deg = station_server.state()["joint_targets_deg"]["mast_roll"]
    type_slider(page, "mast_roll (deg)", round(start_deg + (60.0 if start_deg < 0 else -60.0), 1))
    page.get_by_text("Waits for Go:").wait_for(timeout=20_000)  # a 60-degree move
    button(page, "Go").click()
    station_server.wait_state(
        lambda s: max(abs(v) for v in s["measured_velocities_deg_s"]) > 0.05,
        timeout_s=20,
        what="the arm moving in teleop",
    )
    # The page's main thread hangs (a stuck script): its websocket stays open, but it no
    # longer answers the UI's probe, so the watchdog stops the arm (the server's operator
    # timeout is 5 s here, see conftest.py).
    page.evaluate(
        "() => { setTimeout(() => { const t = Date.now(); "
        "while (Date.now() - t < 12000) {} }, 0); }"
    )
    stopped = station_server.wait_state(
        lambda s: s["mode"] == "stopped", timeout_s=30, what="the stop of a frozen page"
    )
    assert any("silent" in reason for reason in stopped["stop_reasons"]), stopped["stop_reasons"]
    station_server.wait_state(lambda s: s["at_rest"], timeout_s=30, what="the arm at rest")
    # The page comes back, and says who holds control now.
    page.get_by_text("Nobody holds control").wait_for(timeout=40_000)


def test_closing_the_operators_tab_releases_control_with_the_arm_stopped(pages, station_server):
    pages["operator"].close()
    state = station_server.wait_state(
        lambda s: s["operator"] is None, timeout_s=15, what="control released on tab close"
    )
    assert state["mode"] == "stopped"
    watcher = pages["watcher"]
    # The request was the closed tab's to answer: control is free, not handed over.
    watcher.get_by_text("Nobody holds control").wait_for(timeout=20_000)
    assert button(watcher, "Take control").is_enabled()
    assert math.isfinite(state["tcp_ft"]["x_ft"])


def test_a_browser_without_a_session_sees_the_login_page_not_the_scene(
    station_server, other_browser
):
    page = other_browser.new_page()
    sockets: list[str] = []
    page.on("websocket", lambda socket: sockets.append(socket.url))
    page.goto(station_server.ui)
    page.wait_for_url("**/login?next=/", timeout=20_000)
    assert page.get_by_role("button", name="Sign in").is_visible()
    assert page.get_by_role("button", name="E-STOP").is_visible()  # a stop for anyone
    page.wait_for_timeout(1000)
    assert sockets == []  # the scene's websocket was never even opened
    page.close()


def _sign_in(browser: Any, server: Any, user: str, role: str) -> None:
    """Sign `browser` in with the login form as a new `user` of `role`."""
    password = f"{role} password 1"
    server.add_user(user, role, password)
    page = browser.new_page()
    page.goto(server.ui)
    page.wait_for_url("**/login?next=/", timeout=20_000)
    page.fill('input[name="user"]', user)
    page.fill('input[name="password"]', password)
    page.get_by_role("button", name="Sign in").click()
    page.wait_for_url(server.ui, timeout=20_000)
    page.close()


def test_a_viewer_sees_the_scene_with_every_control_disabled(station_server, other_browser):
    _sign_in(other_browser, station_server, "vic", "viewer")
    viewer = open_station(other_browser, station_server.ui)
    viewer.get_by_text("Signed in as vic (viewer)").wait_for(timeout=20_000)
    assert (
        button(viewer, "Take control").is_disabled()
        or button(viewer, "Ask for control").is_disabled()
    )
    assert not button(viewer, "E-STOP").is_disabled()
    assert all(info["disabled"] for info in sliders(viewer).values())
    assert viewer.get_by_text("Recordings", exact=True).count() == 0  # an engineer's folder
    assert viewer.locator("#emma-jogpad").count() == 0  # an operator's
    _shot(viewer, "viewer")
    viewer.close()


def test_an_engineer_opens_a_recordings_replay_in_a_new_tab(
    station_server, other_browser, tmp_path
):
    # A short recorded session (80 states) among the station's own recordings.
    session = record_session(tmp_path)
    copy = station_server.data / "recordings" / session.path.name
    copy.parent.mkdir(exist_ok=True)  # the station's own recorder is off in these tests
    copy.write_bytes(session.path.read_bytes())
    _sign_in(other_browser, station_server, "erin", "engineer")
    page = open_station(other_browser, station_server.ui)
    page.get_by_text("Recordings", exact=True).click()
    row = page.locator(f'[data-emma-recording="{copy.name}"]')
    row.wait_for(timeout=30_000)
    assert " s · " in row.inner_text() and "kB" in row.inner_text()  # its length, its size
    with other_browser.expect_page() as opened:
        row.get_by_role("link", name="Replay").click()
    replay = opened.value
    replay.wait_for_function(CONNECTED_JS, timeout=60_000)
    replay.get_by_text("REPLAY — not live").wait_for(timeout=60_000)
    replay.get_by_text("Tick 1 (state 1 of 80)").wait_for(timeout=30_000)
    # On the station's one port (viser's client adds its websocket's address to the URL).
    assert replay.url.split("?")[0] == f"{station_server.ui}replay/{copy.name}"
    assert replay.title().startswith("REPLAY (not live)")
    replay.close()
    page.close()
