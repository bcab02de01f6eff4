"""Fixtures of the real-browser tests: one `emma serve` on free ports and one Chromium.

Chromium is Debian's (`/usr/bin/chromium`), driven headless through Playwright with the
flags of shared/BROWSER_TESTING.md (WebGL on SwiftShader). The whole module shares one
server and one browser: each check costs seconds under software WebGL.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

CHROMIUM = Path("/usr/bin/chromium")
REPO = Path(__file__).resolve().parents[2]
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class StationServer:
    """A running `emma serve`: its API base URL, its UI URL and an HTTP client."""

    def __init__(self, process: subprocess.Popen[str], api: str, ui: str, log: Path) -> None:
        self.process = process
        self.api = api
        self.ui = ui
        self.log = log
        self.http = httpx.Client(base_url=api, timeout=10.0)

    def state(self) -> dict[str, Any]:
        response = self.http.get("/api/v1/state")
        response.raise_for_status()
        return response.json()

    def wait_state(self, predicate: Any, *, timeout_s: float, what: str) -> dict[str, Any]:
        """Poll the state until `predicate(state)`; fail saying `what` did not happen."""
        deadline = time.monotonic() + timeout_s
        state = self.state()
        while not predicate(state):
            if time.monotonic() > deadline:
                pytest.fail(f"{what} did not happen within {timeout_s} s; last state: {state}")
            time.sleep(0.1)
            state = self.state()
        return state


@pytest.fixture(scope="module")
def station_server() -> Iterator[StationServer]:
    if not CHROMIUM.exists():
        pytest.skip("Chromium is not installed (apt-get install chromium)")
    data = Path(tempfile.mkdtemp(prefix="emma-browser-"))
    api_port, ui_port = _free_port(), _free_port()
    # Software WebGL stalls the page's main thread for over a second when the scene changes
    # (seen: 1.2 s as robotic mode starts), and the page's liveness probe then goes silent:
    # the station's default 1 s would stop the arm mid-check. The watchdog's own timing is
    # tested with a fake clock (tests/emma/test_controller.py, tests/app/ui).
    env = {**os.environ, "EMMA_DATA": str(data), "EMMA_OPERATOR_TIMEOUT_S": "5"}
    log_path = data / "serve.log"
    log = log_path.open("w")
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "app.cli",
            "serve",
            "--port",
            str(api_port),
            "--ui-port",
            str(ui_port),
            "--log-level",
            "warning",
        ],
        cwd=REPO,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        text=True,
    )
    api = f"http://127.0.0.1:{api_port}"
    ui = None
    deadline = time.monotonic() + 300.0  # a first start compiles the kernels
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"emma serve exited: {log_path.read_text()[-2000:]}")
        # viser takes the next port when ours was taken meanwhile: read the one it says.
        match = re.search(r"UI (http://[\w.:]+)", log_path.read_text())
        try:
            if match and httpx.get(f"{api}/api/v1/health", timeout=1.0).status_code == 200:
                ui = match.group(1)
                break
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    if ui is None:
        process.terminate()
        pytest.fail(f"emma serve did not come up: {log_path.read_text()[-2000:]}")
    server = StationServer(process, api, ui, log_path)
    try:
        yield server
    finally:
        server.http.close()
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
        log.close()
        shutil.rmtree(data, ignore_errors=True)


@pytest.fixture(scope="module")
def browser_context() -> Iterator[Any]:
    sync_api = pytest.importorskip("playwright.sync_api")
    profile = tempfile.mkdtemp(prefix="emma-chromium-")
    with sync_api.sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            profile,
            executable_path=str(CHROMIUM),
            headless=True,
            viewport={"width": 800, "height": 500},
            args=CHROMIUM_ARGS,
        )
        try:
            yield context
        finally:
            context.close()
    shutil.rmtree(profile, ignore_errors=True)
