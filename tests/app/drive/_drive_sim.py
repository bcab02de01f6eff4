"""A real `emma drive-sim` process on a free loopback port, for the drive link's tests."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class DriveSim:
    """One simulator process: its URL, its state file, and a way to start it again."""

    def __init__(self, folder: Path, *extra: str, port: int | None = None) -> None:
        self.folder = folder
        self.port = port or free_port()
        self.url = f"opc.tcp://127.0.0.1:{self.port}"
        self.state_file = folder / "arm.json"
        self.extra = extra
        self.log = folder / "drive-sim.log"
        self.process: subprocess.Popen[str] | None = None

    def start(self) -> DriveSim:
        command = [sys.executable, "-m", "app.cli", "drive-sim", "--port", str(self.port),
                   "--state", str(self.state_file), *self.extra]  # fmt: skip
        self.log.write_text("")
        self.process = subprocess.Popen(
            command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=self.log.open("a"), text=True
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                pytest.fail(f"emma drive-sim exited: {self.log.read_text()[-2000:]}")
            if f"serving the drive controller at {self.url}" in self.log.read_text():
                return self
            time.sleep(0.1)
        self.stop()
        pytest.fail(f"emma drive-sim did not come up: {self.log.read_text()[-2000:]}")

    def kill(self) -> None:
        assert self.process is not None
        self.process.kill()
        self.process.wait()

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


@contextmanager
def drive_sim(folder: Path, *extra: str) -> Iterator[DriveSim]:
    sim = DriveSim(folder, *extra).start()
    try:
        yield sim
    finally:
        sim.stop()


def wait_for(
    predicate: Callable[[], object],
    what: str,
    timeout_s: float = 20.0,
    said: Callable[[], object] | None = None,
) -> None:
    """Until `predicate()` is true (polled every 20 ms), or fail saying `what` (and what
    `said()` tells of the state then)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.02)
    pytest.fail(f"{what} did not happen within {timeout_s:g} s; {said() if said else ''}")
