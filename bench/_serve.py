"""What the benchmarks that run a real `emma serve` share: the station as a subprocess, its
users, a CPU-bound neighbour, load generators in processes of their own, and spreads.

    serve = Serve(ui=True)               # emma serve on a free port, its own data folder
    serve.wait_ready()
    token = serve.sign_in()              # an admin's bearer token, used by serve.http
    cookie = serve.session_cookie("ana", "viewer")   # a signed-in browser's cookie
    with Neighbour():                    # another program, CPU-bound, on the same cores
        ...
"""

from __future__ import annotations

import math
import multiprocessing
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import numpy as np

REPO = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def spread(values: list[float], digits: int = 3) -> dict[str, float | None]:
    """p50, p99 and max of `values` (and how many)."""
    if not values:
        return {"p50": None, "p99": None, "max": None, "n": 0}
    array = np.asarray(values, dtype=float)
    return {
        "p50": round(float(np.percentile(array, 50)), digits),
        "p99": round(float(np.percentile(array, 99)), digits),
        "max": round(float(array.max()), digits),
        "n": len(values),
    }


class Serve:
    """`emma serve` as a subprocess on a free port, with its own data folder.

    ui: start the 3-D UI (the gateway and viser) too. env: more environment variables.
    cache_dir: numba's cache folder (a fresh one: a cold start).
    """

    def __init__(
        self,
        *,
        ui: bool = False,
        env: dict[str, str] | None = None,
        cache_dir: Path | None = None,
        args: tuple[str, ...] = (),
    ) -> None:
        self.data = Path(tempfile.mkdtemp(prefix="emma-bench-"))
        self.port = free_port()
        environment = {**os.environ, "EMMA_OPERATOR_TIMEOUT_S": "10", **(env or {})}
        if cache_dir is not None:
            environment["NUMBA_CACHE_DIR"] = str(cache_dir)
        self.log = (self.data / "serve.log").open("w")
        self.started = time.monotonic()
        command = [sys.executable, "-m", "app.cli", "serve", "--port", str(self.port),
                   "--data", str(self.data), "--log-level", "warning", *args]  # fmt: skip
        if not ui:
            command.append("--no-ui")
        self.ui = ui
        self.process = subprocess.Popen(
            command, cwd=REPO, env=environment, stdout=self.log, stderr=subprocess.STDOUT
        )
        self.url = f"http://127.0.0.1:{self.port}"
        self.http = httpx.Client(base_url=self.url, timeout=60.0)

    def wait_ready(self, timeout_s: float = 900.0) -> float:
        """Seconds from the start of the process to /health "ready" (and the UI up)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise SystemExit(f"emma serve exited: {self.log_tail()}")
            try:
                health = self.http.get("/api/v1/health", timeout=2.0).json()
                if health["status"] == "ready" and (not self.ui or health["ui_url"]):
                    return time.monotonic() - self.started
            except (httpx.HTTPError, ValueError, KeyError):
                pass
            time.sleep(0.05)
        raise SystemExit(f"emma serve not ready: {self.log_tail()}")

    def _store(self) -> Any:
        from app.access.store import AccessStore

        return AccessStore(self.data / "station.sqlite3")

    def token(self, name: str, role: str) -> str:
        """A bearer token of a new user `name` with `role` (as `emma users token` makes)."""
        store = self._store()
        try:
            if store.user(name) is None:
                store.add_user(name, role, None)
            return str(store.create_token(name, label="bench"))
        finally:
            store.close()

    def sign_in(self) -> str:
        """An admin's bearer token, used from here on by `self.http`."""
        token = self.token("bench", "admin")
        self.http.headers["Authorization"] = f"Bearer {token}"
        return token

    def add_user(self, name: str, role: str, password: str) -> None:
        store = self._store()
        try:
            store.add_user(name, role, password)
        finally:
            store.close()

    def session_cookie(self, name: str, role: str) -> str:
        """A `Cookie` header of a signed-in browser of user `name` (made like a sign-in)."""
        from app.access.web import Gate
        from app.settings import Settings

        store = self._store()
        try:
            if store.user(name) is None:
                store.add_user(name, role, None)
            user = store.user(name)
            assert user is not None
            gate = Gate(Settings(data=self.data), store)
            set_cookie = gate.sign_in(user)
        finally:
            store.close()
        return set_cookie.split(";", 1)[0]

    def log_tail(self) -> str:
        self.log.flush()
        return (self.data / "serve.log").read_text()[-3000:]

    def state(self) -> dict[str, Any]:
        return dict(self.http.get("/api/v1/state").json())

    def close(self) -> None:
        self.http.close()
        self.process.terminate()
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
        self.log.close()
        shutil.rmtree(self.data, ignore_errors=True)


NEIGHBOUR = "import time\nwhile True:\n    sum(i * i for i in range(1000))\n"


class Neighbour:
    """Another program, CPU-bound (at the normal priority), beside the station: the
    station shares its machine."""

    def __init__(self, processes: int = 1) -> None:
        self._count = processes
        self._processes: list[subprocess.Popen[bytes]] = []

    def __enter__(self) -> Neighbour:
        for _ in range(self._count):
            self._processes.append(subprocess.Popen([sys.executable, "-c", NEIGHBOUR]))
        return self

    def __exit__(self, *exc: object) -> None:
        for process in self._processes:
            process.send_signal(signal.SIGKILL)
            process.wait()
        self._processes.clear()


def _generator(target: Callable[..., None], *args: Any) -> None:
    # In the field the clients are other machines; here they share the station's cores,
    # so they run below it (nice 10): the figures measure the station, not how much CPU
    # the generators themselves take from it.
    os.nice(10)
    target(*args)


class Loads:
    """Load generators, each in its own process (nice 10): `target(*args, stop, counter)`
    runs until `stop` is set and counts what it did in `counter`."""

    def __init__(self, loads: list[tuple[str, Callable[..., None], tuple[Any, ...]]]) -> None:
        context = multiprocessing.get_context("spawn")
        self.stop = context.Event()
        self.counters: list[tuple[str, Any]] = []
        self.processes = []
        for name, target, args in loads:
            counter = context.Value("q", 0)
            self.counters.append((name, counter))
            process = context.Process(
                target=_generator, args=(target, *args, self.stop, counter), daemon=True
            )
            process.start()
            self.processes.append(process)
        self.started = time.monotonic()

    def close(self) -> dict[str, float]:
        """Stop every generator; what each kind did per second."""
        seconds = time.monotonic() - self.started
        self.stop.set()
        for process in self.processes:
            process.join(timeout=30.0)
            if process.is_alive():
                process.terminate()
        rates: dict[str, float] = {}
        for name, counter in self.counters:
            rates[name] = rates.get(name, 0.0) + counter.value / seconds
        return {name: round(rate, 2) for name, rate in rates.items()}


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def replan(url: str, token: str, stop: Any, counter: Any) -> None:
    """A new robotic target every 20 ms: a small circle round a point the arm reaches."""
    with httpx.Client(base_url=url, timeout=60.0, headers=bearer(token)) as http:
        centre = np.array([25.0, 0.0, 15.0])
        t0 = time.monotonic()
        next_at = t0
        while not stop.is_set():
            t = time.monotonic() - t0
            target = centre + 1.5 * np.array([math.cos(0.5 * t), math.sin(0.5 * t), 0.0])
            x, y, z = (float(v) for v in target)
            response = http.put("/api/v1/target", json={"x_ft": x, "y_ft": y, "z_ft": z})
            if response.status_code == 200:
                with counter.get_lock():
                    counter.value += 1
            next_at += 0.02
            time.sleep(max(0.0, next_at - time.monotonic()))


def count(counter: Any, n: int = 1) -> None:
    with counter.get_lock():
        counter.value += n
