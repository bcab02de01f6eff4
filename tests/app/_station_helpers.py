"""Helpers shared by the station tests (imported by name: pytest puts this folder on the path).

Small job specs, a free port, the check that an answer is an RFC 9457 problem, and
signed-in clients.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import httpx
import pytest

if TYPE_CHECKING:
    from fastapi.testclient import TestClient

    from app.station import Station

PROBLEM = "application/problem+json"

# A small, fast job: 4 x 5 nodes, few co-evolution passes (about 2 s of training).
SMALL_JOB: dict[str, Any] = {
    "grid": {"kind": "plane", "x_range_ft": [15, 36], "z_range_ft": [1, 29], "spacing_ft": 7},
    "settings": {"coevolution_passes": 10},
}
# Big enough to still be running when a test cancels it (80 nodes, default settings).
LONG_JOB: dict[str, Any] = {"grid": {"kind": "plane", "spacing_ft": 3}}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def assert_problem(response: Any, status: int, *words: str) -> dict[str, Any]:
    """`response` is a problem details answer of `status` whose detail holds `words`."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM
    body = response.json()
    assert body["status"] == status
    assert body["type"].startswith("urn:emma:problem:")
    for word in words:
        assert word in body["detail"], body["detail"]
    return dict(body)


def token_for(station: Station, name: str, role: str) -> str:
    """A bearer token of a new user `name` with `role` (no password)."""
    station.access.add_user(name, role, None)
    return station.access.create_token(name, label="tests")


def signed_in_client(station: Station, role: str = "admin", name: str | None = None) -> TestClient:
    """A TestClient of `station`'s app with a bearer token of a new user of `role`."""
    from fastapi.testclient import TestClient

    from app.api.main import create_app

    token = token_for(station, name or f"{role}1", role)
    return TestClient(create_app(station), headers={"Authorization": f"Bearer {token}"})


REPO = Path(__file__).resolve().parents[2]


class Serve:
    """A running `emma serve` subprocess: its base URL, its printed login URL, its data
    folder and an HTTP client with an admin token."""

    def __init__(
        self, process: subprocess.Popen[str], api: str, data: Path, log: Path, verify: Any = True
    ) -> None:
        self.process, self.api, self.data, self.log = process, api, data, log
        self.port = 0
        self.http = httpx.Client(base_url=api, timeout=10.0, verify=verify)

    def state(self) -> dict[str, Any]:
        return dict(self.http.get("/api/v1/state").json())

    def wait(self, predicate: Callable[[], bool], what: str, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                pytest.fail(f"{what}: not within {timeout_s} s; log:\n{self.log.read_text()}")
            time.sleep(0.05)

    @property
    def login_url(self) -> str:
        match = re.search(r"sign in \(once\) at (\S+)", self.log.read_text())
        assert match, self.log.read_text()
        return match.group(1)

    def token(self, name: str, role: str) -> str:
        """A bearer token of a new user (made in the station's store, as `emma users`)."""
        from app.access.store import AccessStore

        store = AccessStore(self.data / "station.sqlite3")
        try:
            store.add_user(name, role, None)
            return store.create_token(name)
        finally:
            store.close()


def start_serve(
    data: Path,
    tables: Path,
    *extra: str,
    verify: Any = True,
    env: dict[str, str] | None = None,
    record: bool = False,
    eager: bool = False,
) -> Serve:
    """`emma serve` on a free port with `data` and the committed `tables`, ready (HTTPS
    when `extra` gives a certificate: `verify` is then the client's SSL context); `env`:
    more settings (EMMA_...). record: the flight recorder on (off unless a test reads what
    it records: its process and its steady work are CPU the suite shares). eager: the
    heavy work's worker processes start with the station, as `emma serve`'s do (else each
    lane on its first call: four processes and their warm-ups fewer at every start)."""
    port = free_port()
    station_env = {
        "EMMA_RECORDING": "true" if record else "false",
        "EMMA_EAGER_WORKERS": "true" if eager else "false",
    }
    env = {**os.environ, "EMMA_TABLES_DIR": str(tables), **station_env, **(env or {})}
    log = data / "serve.log"
    data.mkdir(parents=True, exist_ok=True)
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--data", str(data),
         "--log-level", "warning", *extra],
        cwd=REPO, env=env, stdout=log.open("w"), stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    scheme = "https" if "--tls-cert" in extra else "http"
    serve = Serve(process, f"{scheme}://127.0.0.1:{port}", data, log, verify)
    serve.port = port

    def ready() -> bool:
        if process.poll() is not None:
            pytest.fail(f"emma serve exited early:\n{log.read_text()}")
        try:
            health = serve.http.get("/api/v1/health", timeout=1.0)
            body = health.json() if health.status_code == 200 else {}
            # Ready (kernels compiled, the loop ticks), and the UI up unless it is off.
            return body.get("status") == "ready" and ("--no-ui" in extra or body["ui_url"])
        except httpx.HTTPError:
            return False

    try:
        serve.wait(ready, "emma serve ready (kernels compile on a first start)", timeout_s=300.0)
        serve.http.headers["Authorization"] = f"Bearer {serve.token('tests-admin', 'admin')}"
    except BaseException:  # a station that never came up must not outlive the test run
        process.kill()
        process.wait(30)
        raise
    return serve
