"""`emma serve --drive opc.tcp://...` against a real `emma drive-sim`: the whole chain on one
machine (REST, web tier, controller process, network, drives), and bad drive settings
refused before anything starts (exit code 2, saying what is wrong)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from _drive_sim import DriveSim, drive_sim
from _station_helpers import Serve, assert_problem, start_serve

from app.cli import main
from app.drive.certificates import make_certificates


@pytest.fixture(scope="module")
def chain(
    tmp_path_factory: pytest.TempPathFactory, committed_tables: Path
) -> Iterator[tuple[Serve, DriveSim]]:
    folder = tmp_path_factory.mktemp("chain")
    with drive_sim(folder) as sim:
        # The simulator shares a loaded machine with the suite: a generous feedback timeout
        # (the 35 ms default's figures are bench/drive.py's).
        serve = start_serve(
            folder / "data", committed_tables, "--no-ui", "--drive", sim.url,
            env={"EMMA_DRIVE_FEEDBACK_TIMEOUT_MS": "300"},
        )  # fmt: skip
        try:
            yield serve, sim
        finally:
            serve.process.terminate()
            serve.process.wait(60)


def test_the_station_commands_the_drive_controller_and_reports_it(
    chain: tuple[Serve, DriveSim],
) -> None:
    serve, sim = chain
    health = serve.http.get("/api/v1/health").json()
    assert health["drive"] == f"the drive controller at {sim.url} (unencrypted)"
    assert health["drive_state"]["kind"] == "opcua"
    serve.wait(lambda: serve.state()["drive"]["status"] == "ok", "the drives enabled")
    assert serve.http.put("/api/v1/mode", json={"mode": "robotic"}).status_code == 200
    target = {"x_ft": 22.0, "y_ft": 0.0, "z_ft": 15.0}
    assert serve.http.put("/api/v1/target", json=target).status_code == 200
    serve.wait(lambda: not serve.state()["at_rest"], "the arm moving")
    serve.wait(lambda: serve.state()["at_rest"], "the arm arrived", timeout_s=120.0)
    state = serve.state()
    tcp = state["tcp_ft"]
    assert state["fault"] is None and not state["stop_reasons"], state
    assert abs(tcp["x_ft"] - 22.0) < 0.05 and abs(tcp["z_ft"] - 15.0) < 0.05, tcp
    assert state["measured_deg"] == state["angles_deg"]
    drive = state["drive"]
    assert drive["link"] == "up" and drive["round_trip_ms"] < 1000 and not drive["faults"]
    assert max(abs(e) for e in drive["following_error_deg"]) < 0.05


def test_a_lost_link_refuses_motion_with_503_and_the_reason(
    chain: tuple[Serve, DriveSim],
) -> None:
    serve, sim = chain
    sim.kill()
    try:
        serve.wait(lambda: serve.state()["drive"]["status"] == "link lost", "the link lost")
        state = serve.state()
        assert state["fault"].startswith("DRIVE LINK LOST"), state["fault"]
        answer = serve.http.put("/api/v1/mode", json={"mode": "teleop"})
        assert_problem(answer, 503, "DRIVE LINK LOST")
        assert "DRIVE LINK LOST" in " ".join(serve.http.get("/api/v1/health").json()["problems"])
        faults = [
            r for r in serve.http.get("/api/v1/audit").json()["records"] if r["kind"] == "fault"
        ]
        assert any(r["reason"].startswith("DRIVE LINK LOST") for r in faults), faults
        assert all(r["source"] == "station" and r["client"] == "controller" for r in faults)
    finally:
        sim.start()
    serve.wait(lambda: serve.state()["drive"]["link"] == "up", "the link back")
    serve.wait(lambda: serve.state()["at_rest"], "the arm at rest")
    assert serve.http.post("/api/v1/reset").status_code == 200
    serve.wait(lambda: serve.state()["drive"]["status"] == "ok", "the drives enabled again")


def serve_exit(tmp_path: Path, capsys: pytest.CaptureFixture[str], *drive: str) -> tuple[int, str]:
    """`emma serve` with `drive` settings, in this process (they are refused before anything
    starts; `python -m app.cli` exits with what `main` returns): the code and stderr."""
    code = main(["serve", "--no-ui", "--port", "0", "--data", str(tmp_path / "data"), *drive])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    ("drive", "words"),
    [
        (("--drive", "http://127.0.0.1:4840"), "a drive address is opc.tcp://HOST:PORT or sim"),
        (("--drive", "opc.tcp://127.0.0.1:99999"), "its port is not 1-65535"),
        (("--drive", "opc.tcp://10.20.30.40:4840"), "must be encrypted"),
        (("--drive", "opc.tcp://10.20.30.40:4840", "--drive-cert", "nope.der"), "missing"),
        (("--drive", "sim", "--drive-insecure", "--drive-cert", "x"), "the simulated drives"),
    ],
)
def test_bad_drive_settings_exit_2_saying_what_is_wrong(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], drive: tuple[str, ...], words: str
) -> None:
    code, said = serve_exit(tmp_path, capsys, *drive)
    assert code == 2, said
    assert words in said, said


def test_a_certificate_that_is_not_one_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    made = make_certificates(tmp_path / "certs")
    garbage = tmp_path / "garbage.der"
    garbage.write_text("not a certificate")
    code, said = serve_exit(
        tmp_path, capsys, "--drive", "opc.tcp://10.20.30.40:4840", "--drive-cert", str(garbage),
        "--drive-key", str(made.client_key), "--drive-server-cert", str(made.server_certificate),
    )  # fmt: skip
    assert code == 2 and "is not a PEM or DER certificate or key" in said, said
