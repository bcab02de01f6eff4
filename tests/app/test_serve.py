"""`emma serve` as a subprocess: comes up, drives the arm, stops cleanly; and a killed
server's running job is marked interrupted at the next start."""

from __future__ import annotations

import math
import signal
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from _station_helpers import Serve, free_port, start_serve

from app.cli import main
from app.jobs import JobStore
from app.settings import Settings
from app.station import Station

LONG_JOB = {"name": "long", "grid": {"kind": "plane", "spacing_ft": 3}}


@pytest.fixture
def serve_factory(tmp_path: Path, committed_tables: Path) -> Iterator[Callable[..., Serve]]:
    started: list[Serve] = []

    def factory(*extra: str) -> Serve:
        serve = start_serve(tmp_path / "data", committed_tables, *extra, record=True, eager=True)
        started.append(serve)
        return serve

    yield factory
    for serve in started:
        if serve.process.poll() is None:
            serve.process.kill()
            serve.process.wait(10)
        serve.http.close()


def test_serve_drives_the_arm_and_stops_cleanly_on_sigint(
    serve_factory: Callable[..., Serve], tmp_path: Path
) -> None:
    live_port = free_port()
    serve = serve_factory("--foxglove", f"127.0.0.1:{live_port}")
    http = serve.http
    assert http.get("/api/v1/health").json()["ui_url"] == serve.api + "/"
    _foxglove_sees_the_channels(live_port)
    assert http.get("/station").status_code == 200

    # Teleop: a joint target, followed until the measured angle arrives.
    assert http.put("/api/v1/mode", json={"mode": "teleop"}).status_code == 200
    start_deg = serve.state()["angles_deg"][2]
    response = http.put("/api/v1/joints", json={"angles_deg": {"stage2_pitch": start_deg + 2.0}})
    assert response.status_code == 200, response.text
    serve.wait(
        lambda: abs(serve.state()["angles_deg"][2] - (start_deg + 2.0)) < 0.05,
        "stage2_pitch reaching its target",
    )

    # Robotic: a TCP target a little away, followed until the TCP arrives.
    assert http.put("/api/v1/mode", json={"mode": "robotic"}).status_code == 200
    tcp = serve.state()["tcp_ft"]
    target = {"x_ft": tcp["x_ft"] + 0.5, "y_ft": 0.0, "z_ft": tcp["z_ft"] - 0.5}
    response = http.put("/api/v1/target", json=target)
    assert response.status_code == 200, response.text

    def arrived() -> bool:
        now = serve.state()["tcp_ft"]
        return math.dist(now.values(), target.values()) < 1.0 / 12.0

    serve.wait(arrived, "the TCP reaching the target")

    # A running job at Ctrl-C is cancelled and recorded as such.
    job = http.post("/api/v1/training-jobs", json=LONG_JOB).json()
    serve.wait(lambda: http.get(job["links"]["self"]).json()["status"] == "running", "job running")
    serve.process.send_signal(signal.SIGINT)
    assert serve.process.wait(timeout=30) == 0, serve.log.read_text()
    assert "stopped cleanly" in serve.log.read_text()
    store = JobStore(tmp_path / "data" / "jobs.sqlite3")
    record = store.get(job["id"])
    store.close()
    assert record is not None and record.status == "cancelled"
    _the_flight_recorder_kept_every_state(tmp_path / "data" / "recordings", serve)


def _foxglove_sees_the_channels(port: int) -> None:
    """`--foxglove`: a client of Foxglove's protocol is told of every recorded channel."""
    import json

    from websockets.sync.client import connect

    from app.recorder.channels import CHANNELS

    topics: set[str] = set()
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as socket:  # type: ignore[list-item]
        while topics != {c.topic for c in CHANNELS}:
            message = json.loads(socket.recv(timeout=10))
            if message.get("op") == "advertise":
                topics |= {c["topic"] for c in message["channels"]}


def _the_flight_recorder_kept_every_state(folder: Path, serve: Serve) -> None:
    """The recorder (always on) wrote every state the controller published, one after the
    other, through the stop, and closed its file cleanly; the world first, and the audit
    trail's records of the commands (each linked to its request)."""
    import json

    from app.recorder.channels import AUDIT, WORLD
    from app.recorder.files import recordings
    from app.recorder.read import about, messages, states

    assert "recording every state to" in serve.log.read_text()
    (path,) = recordings(folder)
    recorded = [state for _, state in states(path)]
    ticks = [state.tick for state in recorded]
    assert about(path).complete and len(ticks) > 100
    assert ticks == list(range(ticks[0], ticks[-1] + 1)), "a published state is missing"
    assert {"teleop", "robotic"} <= {state.mode for state in recorded}
    assert recorded[-1].mode == "stopped" and recorded[-1].at_rest
    topics = [topic for topic, _, _ in messages(path)]
    assert topics[0] == WORLD
    audit = [json.loads(data) for topic, _, data in messages(path) if topic == AUDIT]
    kinds = [record["kind"] for record in audit]
    assert {"mode", "joints", "target"} <= set(kinds), kinds
    assert [r["seq"] for r in audit] == sorted(r["seq"] for r in audit)


def test_a_killed_servers_running_job_is_interrupted_at_the_next_start(
    serve_factory: Callable[..., Serve], make_settings: Callable[..., Settings]
) -> None:
    serve = serve_factory("--no-ui")
    job = serve.http.post("/api/v1/training-jobs", json=LONG_JOB).json()
    serve.wait(
        lambda: serve.http.get(job["links"]["self"]).json()["status"] == "running",
        "job running",
    )
    serve.process.kill()
    serve.process.wait(10)
    with Station(make_settings()) as station:
        record = station.jobs.get(job["id"])
        assert record.status == "interrupted"
        assert record.error and "server stopped" in record.error
        assert record.finished_at is not None
    # The station killed outright leaves its recording readable (to its last chunk at
    # worst: the recorder, its own process, finishes the file when the station is gone).
    from app.recorder.files import recordings
    from app.recorder.read import states

    (path,) = recordings(serve.data / "recordings")
    ticks = [state.tick for _, state in states(path)]
    assert ticks and ticks == list(range(ticks[0], ticks[-1] + 1))


def test_serve_refuses_an_exposed_bind_without_tls(
    committed_tables: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("EMMA_TABLES_DIR", str(committed_tables))
    assert main(["serve", "--host", "0.0.0.0", "--no-ui"]) == 2
    assert "needs TLS" in capsys.readouterr().err


def test_serve_refuses_a_live_foxglove_bind_off_loopback(
    committed_tables: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("EMMA_TABLES_DIR", str(committed_tables))
    assert main(["serve", "--foxglove", "0.0.0.0:8765", "--no-ui"]) == 2
    err = capsys.readouterr().err
    assert "loopback only" in err and "SSH tunnel" in err


def test_serve_refuses_an_unknown_table(
    committed_tables: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("EMMA_TABLES_DIR", str(committed_tables))
    assert main(["serve", "--table", "nope", "--no-ui", "--data", str(tmp_path)]) == 2
    assert "no table named 'nope'" in capsys.readouterr().err


def test_serve_refuses_a_port_in_use_naming_it_and_the_flag(
    committed_tables: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import socket

    monkeypatch.setenv("EMMA_TABLES_DIR", str(committed_tables))
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        code = main(["serve", "--port", str(port), "--no-ui", "--data", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert f"port {port} on 127.0.0.1 is in use" in err and "--port" in err
    assert "stopped cleanly" not in err


def test_a_damaged_job_store_is_refused_with_the_way_out_and_reset_keeps_a_copy(
    committed_tables: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("EMMA_TABLES_DIR", str(committed_tables))
    data = tmp_path / "data"
    data.mkdir()
    (data / "jobs.sqlite3").write_bytes(b"this is not a database, it was a disk error" * 100)
    args = ["serve", "--no-ui", "--data", str(data), "--port", str(free_port())]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "jobs.sqlite3 is damaged" in err and "--reset-jobs" in err
    from app.jobs import reset_job_store

    kept = reset_job_store(data / "jobs.sqlite3")
    assert kept is not None and kept.read_bytes().startswith(b"this is not a database")
    assert not (data / "jobs.sqlite3").exists()
