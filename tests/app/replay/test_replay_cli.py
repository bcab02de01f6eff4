"""`emma replay`: a missing file, a file that is not MCAP, a recording without a state and
a port in use each exit 2 saying so; on a recording it serves the replay's page until
Ctrl-C, then exits 0."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from _recordings import record_session
from foxglove import messages as fox

from app.cli import main
from app.recorder.channels import CHANNELS, LOG, log_message
from app.recorder.files import RecordingFiles

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record_session(tmp_path_factory.mktemp("session")).path


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(["replay", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("emma replay: ")
    return err


def test_a_missing_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert "no such file" in _refused([str(tmp_path / "nowhere.mcap")], capsys)


def test_a_file_that_is_not_mcap_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("not a recording")
    assert "not an MCAP recording" in _refused([str(notes)], capsys)


def test_a_recording_without_a_state_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    files = RecordingFiles(tmp_path, CHANNELS, max_bytes=10**9, file_bytes=10**8, file_seconds=60.0)
    files.write(LOG, 10**18, log_message(1e9, fox.LogLevel.Info, "e-stop reset"))
    path = files.path
    files.close()
    assert "no controller state on /emma/state" in _refused([str(path)], capsys)


def test_a_port_in_use_is_refused_naming_it(
    recorded: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        err = _refused([str(recorded), "--port", str(port)], capsys)
    assert f"port {port} is in use: choose another with --port" in err
    assert "port 70000" in _refused([str(recorded), "--port", "70000"], capsys)


def test_it_serves_the_replay_until_ctrl_c(recorded: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "replay", str(recorded), "--port", str(port)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        lines = []
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            line = process.stdout.readline()
            lines.append(line)
            if f"http://127.0.0.1:{port}/" in line or not line:
                break
        said = [line for line in lines if line.startswith("REPLAY (not live)")]  # after viser's
        assert said and said[0].startswith(f"REPLAY (not live) of {recorded.name}: 80 states")
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as page:
            assert page.status == 200
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=20) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
