"""`emma replay` in a real Chromium, on a recorded session (a move, an e-stop, audit
records): the page says REPLAY — not live; a step shows the next tick; a jump goes to the
e-stop, with the arm where it was; Play runs the timeline to the last tick. Its screenshot
goes to tests/browser/screenshots/replay.png (not tracked; docs/recording.md shows a copy
from static/screenshots/)."""

from __future__ import annotations

import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from _browser_station import CHROMIUM, CHROMIUM_ARGS, REPO
from _viser_page import CONNECTED_JS, button, node_pose, wait_node_moved

sys.path.insert(0, str(REPO / "tests" / "app" / "replay"))
from _recordings import record_session  # the replay tests' own recordings

SCREENSHOTS = Path(__file__).resolve().parent / "screenshots"

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def replay_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """`emma replay` on a recorded session, on a free port: its page's address."""
    recorded = record_session(tmp_path_factory.mktemp("session")).path
    port = _free_port()
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "replay", str(recorded), "--port", str(port)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        url = f"http://127.0.0.1:{port}/"
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            line = process.stdout.readline()
            if url in line or not line:
                break
        assert process.poll() is None, "emma replay ended"
        yield url
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture(scope="module")
def page(playwright_driver: Any, replay_url: str) -> Iterator[Any]:
    profile = tempfile.mkdtemp(prefix="emma-chromium-")
    context = playwright_driver.chromium.launch_persistent_context(
        profile,
        executable_path=str(CHROMIUM),
        headless=True,
        viewport={"width": 1280, "height": 1000},
        args=CHROMIUM_ARGS,
    )
    try:
        tab = context.new_page()
        tab.goto(replay_url)
        tab.wait_for_function(CONNECTED_JS, timeout=60_000)
        tab.wait_for_function(
            "() => !!(window.__viserMutable?.nodeRefFromName['/arm/stage1'])", timeout=60_000
        )
        # The software-WebGL notice covers the canvas' top-left corner.
        tab.evaluate(
            "() => document.querySelectorAll('.mantine-Notification-closeButton')"
            ".forEach(b => b.click())"
        )
        yield tab
    finally:
        context.close()
        shutil.rmtree(profile, ignore_errors=True)


def _shows(page: Any, text: str, timeout_s: float = 20.0) -> None:
    page.wait_for_function(
        "(text) => document.body.innerText.includes(text)", arg=text, timeout=timeout_s * 1e3
    )


def _row_button(page: Any, row: str, name: str) -> Any:
    """The button `name` of the button row labelled `row`."""
    # The whole label: viser's own settings have "Log Camera to Console".
    label = page.locator("label").filter(has_text=re.compile(rf"^{re.escape(row)}$"))
    return label.locator("xpath=ancestor::div[.//button][1]").get_by_role(
        "button", name=name, exact=True
    )


def test_the_replay_steps_jumps_and_plays_through_the_recording(page: Any) -> None:
    _shows(page, "REPLAY — not live")
    _shows(page, "Tick 1 (state 1 of 80)")
    assert "STOPPED" in page.inner_text("body")

    button(page, "tick ▶").click()
    _shows(page, "Tick 2 (state 2 of 80)")

    before = node_pose(page, "/arm/stage2")
    assert before is not None
    _row_button(page, "Stop or e-stop", "next ▶").click()
    _shows(page, "E-STOP LATCHED")
    _shows(page, "Stops e-stop (the operator's e-stop)")
    wait_node_moved(page, "/arm/stage2", before, timeout_s=20.0)  # the arm as it was then
    _shows(page, "s before ana (operator), ui: estop — accepted")  # the command's record

    button(page, "Play").click()
    _shows(page, "Tick 80 (state 80 of 80)")  # 0.8 s of recording at 1x, to its end
    button(page, "Play").wait_for(timeout=20_000)  # played out: Play again, not Pause

    _row_button(page, "Stop or e-stop", "◀ previous").click()
    _shows(page, "Last event 0.00 s before: stop: e-stop")
    _row_button(page, "Camera", "Side-on").click()
    time.sleep(2.0)  # the camera's move drawn
    SCREENSHOTS.mkdir(exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / "replay.png"))
