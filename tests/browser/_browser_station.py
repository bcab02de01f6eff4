"""What the real-browser tests share (imported by their conftest and by the tests): one
`emma serve` on a free port, and Chromium launched with the flags of
shared/BROWSER_TESTING.md (WebGL on SwiftShader), signed in with the printed login URL.

A module of its own (not `conftest`): test folders each have a conftest, and a test that
imports `conftest` would get whichever folder's came first.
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
from contextlib import contextmanager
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
    """A running `emma serve`: its base URL (the UI at /, REST at /api/v1), the one-time
    login URL it printed, its data folder and an HTTP client with an admin token."""

    def __init__(
        self, process: subprocess.Popen[str], api: str, login_url: str, data: Path, log: Path
    ) -> None:
        self.process = process
        self.api = api
        self.ui = api + "/"
        self.login_url = login_url
        self.data = data
        self.log = log
        self.tokens: dict[str, str] = {}
        self.http = httpx.Client(
            base_url=api, timeout=10.0, headers={"Authorization": f"Bearer {self.token('admin')}"}
        )

    def token(self, role: str) -> str:
        """A bearer token of a user with `role` (made once per role)."""
        if role not in self.tokens:
            from app.access.store import AccessStore

            store = AccessStore(self.data / "station.sqlite3")
            name = f"test-{role}"
            if store.user(name) is None:
                store.add_user(name, role, None)
            self.tokens[role] = store.create_token(name, label="browser tests")
            store.close()
        return self.tokens[role]

    def add_user(self, name: str, role: str, password: str) -> None:
        from app.access.store import AccessStore

        store = AccessStore(self.data / "station.sqlite3")
        store.add_user(name, role, password)
        store.close()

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


@contextmanager
def serve(
    *options: str, operator_timeout_s: float = 5.0, command_timeout_s: float | None = None
) -> Iterator[StationServer]:
    """`emma serve` on a free port with `options` (a world, a table), until the block ends;
    `command_timeout_s`: the controller's command timeout (EMMA_COMMAND_TIMEOUT_S)."""
    if not CHROMIUM.exists():
        pytest.skip("Chromium is not installed (apt-get install chromium)")
    data = Path(tempfile.mkdtemp(prefix="emma-browser-"))
    port = _free_port()
    # Software WebGL stalls the page's main thread for over a second when the scene changes
    # (seen: 1.2 s as robotic mode starts), and the page's liveness probe then goes silent:
    # the station's default 1 s would stop the arm mid-check. The watchdog's own timing is
    # tested with a fake clock (tests/emma/control/test_controller.py, tests/app/ui).
    env = {
        **os.environ,
        "EMMA_DATA": str(data),
        "EMMA_RECORDING": "false",  # the replay tests bring their own recordings
        "EMMA_EAGER_WORKERS": "false",  # each lane's workers on its first call
        "EMMA_OPERATOR_TIMEOUT_S": f"{operator_timeout_s:g}",
        **(
            {}
            if command_timeout_s is None
            else {"EMMA_COMMAND_TIMEOUT_S": f"{command_timeout_s:g}"}
        ),
    }
    log_path = data / "serve.log"
    log = log_path.open("w")
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(port)]
    process = subprocess.Popen(
        [*command, "--log-level", "warning", *options],
        cwd=REPO,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        text=True,
    )
    api = f"http://127.0.0.1:{port}"
    login_url = None
    deadline = time.monotonic() + 300.0  # a first start compiles the kernels
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"emma serve exited: {log_path.read_text()[-2000:]}")
        text = log_path.read_text()
        match = re.search(r"sign in \(once\) at (http://\S+)", text)
        if match and "ready: UI" in text:
            login_url = match.group(1)
            break
        time.sleep(0.2)
    if login_url is None:
        process.terminate()
        pytest.fail(f"emma serve did not come up: {log_path.read_text()[-2000:]}")
    try:
        server = StationServer(process, api, login_url, data, log_path)
    except BaseException:  # a station the tests cannot use must not outlive the run
        process.kill()
        process.wait(30)
        raise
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
        if not os.environ.get("EMMA_KEEP_TEST_DATA"):
            shutil.rmtree(data, ignore_errors=True)


def launch(playwright: Any) -> tuple[Any, str]:
    """A new Chromium with a fresh profile (no cookies): its context and profile folder."""
    profile = tempfile.mkdtemp(prefix="emma-chromium-")
    context = playwright.chromium.launch_persistent_context(
        profile,
        executable_path=str(CHROMIUM),
        headless=True,
        viewport={"width": 800, "height": 500},
        args=CHROMIUM_ARGS,
    )
    return context, profile


@contextmanager
def signed_in(playwright: Any, server: StationServer) -> Iterator[Any]:
    """A Chromium signed in with the login URL `server` printed (the local admin)."""
    context, profile = launch(playwright)
    try:
        page = context.new_page()
        page.goto(server.login_url)
        page.wait_for_url(server.ui, timeout=30_000)
        page.close()
        yield context
    finally:
        context.close()
        shutil.rmtree(profile, ignore_errors=True)
