"""The record is append-only and proves it: a station does not start on a trail trimmed,
zeroed or without its head; the head is never rewritten from the database; a command whose
record cannot be stored is refused (a full disk), and the e-stop still acts and is
recorded once the disk allows."""

from __future__ import annotations

import contextlib
import os
import sqlite3
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from _station_helpers import assert_problem, signed_in_client

from app.access.audit import AuditDamagedError, AuditTrail, check_trail
from app.access.roles import Identity
from app.cli import main
from app.settings import Settings
from app.station import Station
from emma.control.clock import FakeClock

ANA = Identity("ana", "operator", "session", "browser-1")


def _recorded(settings: Settings) -> None:
    """A station that records a few commands and closes."""
    with (
        Station(settings, clock=FakeClock()) as station,
        signed_in_client(station, "operator", name="ana") as ana,
    ):
        ana.put("/api/v1/mode", json={"mode": "teleop"})
        ana.put("/api/v1/speed", json={"speed_scale": 0.5})
        station.audit.flush()


def test_a_trimmed_trail_refuses_to_start_until_accepted(
    make_settings: Callable[..., Settings],
) -> None:
    settings = make_settings()
    _recorded(settings)
    db = sqlite3.connect(settings.store_path)
    last = db.execute("SELECT max(seq) FROM audit").fetchone()[0]
    db.execute("DELETE FROM audit WHERE seq >= ?", (last - 1,))
    db.commit()
    db.close()
    with pytest.raises(AuditDamagedError, match="its head says"):
        Station(settings, clock=FakeClock())
    # Accepted by an admin: it starts, and says so first thing.
    with Station(make_settings(accept_audit_damage=True), clock=FakeClock()) as station:
        station.audit.flush()
        first = station.audit.query(limit=1)[0]
        assert first.kind == "audit-acknowledged" and first.role == "admin"
        assert "its head says" in first.params["found"] and first.params["head_was"] == last
        assert station.audit.verify().ok
    assert check_trail(settings.data) is None


def test_a_zeroed_or_missing_store_and_a_missing_head_are_found(
    make_settings: Callable[..., Settings],
) -> None:
    settings = make_settings()
    _recorded(settings)
    head = settings.data / "audit.head"
    saved = head.read_bytes()
    head.unlink()
    with pytest.raises(AuditDamagedError, match="the head file is missing"):
        Station(settings, clock=FakeClock())
    head.write_bytes(saved)
    assert check_trail(settings.data) is None
    for wal in settings.data.glob("station.sqlite3-*"):
        wal.unlink()
    settings.store_path.write_bytes(b"")  # truncated to 0 bytes
    with pytest.raises(AuditDamagedError, match="is empty, but this folder held one"):
        Station(settings, clock=FakeClock())
    settings.store_path.unlink()
    with pytest.raises(AuditDamagedError, match="is missing, but this folder held one"):
        Station(settings, clock=FakeClock())
    with Station(make_settings(accept_audit_damage=True), clock=FakeClock()) as station:
        station.audit.flush()
        assert station.audit.query(limit=1)[0].kind == "audit-acknowledged"


def test_the_head_is_never_rewritten_from_the_database(
    make_settings: Callable[..., Settings],
) -> None:
    """Delete the last rows under a running station: its next record is not written over
    the gap (it waits), its next command is refused, and verify says what happened."""
    with (
        Station(make_settings(), clock=FakeClock()) as station,
        signed_in_client(station, "operator", name="ana") as ana,
    ):
        assert ana.put("/api/v1/mode", json={"mode": "teleop"}).status_code == 200
        station.audit.flush()
        db = sqlite3.connect(station.settings.store_path)
        db.execute("DELETE FROM audit WHERE seq = (SELECT max(seq) FROM audit)")
        db.commit()
        before = db.execute("SELECT count(*) FROM audit").fetchone()[0]
        # The e-stop acts whatever the trail...
        assert ana.post("/api/v1/estop").status_code == 200
        station.controller.run_ticks(2)
        assert station.controller.state.estopped
        station.audit.flush(1.0)
        assert db.execute("SELECT count(*) FROM audit").fetchone()[0] == before
        assert station.audit.unstored >= 1 and "changed outside" in str(station.audit.problem)
        # ...but a command whose record cannot be written is refused, and says so.
        assert_problem(ana.put("/api/v1/speed", json={"speed_scale": 0.5}), 503, "cannot record")
        assert station.status == "degraded"
        assert any("audit trail cannot record" in p for p in station.problems())
        result = station.audit.verify()
        assert not result.ok and "removed from its end" in str(result.problem)
        db.close()


def test_a_writer_that_stopped_between_its_records_and_its_head_is_not_damage(
    make_settings: Callable[..., Settings],
) -> None:
    settings = make_settings()
    _recorded(settings)
    head = settings.data / "audit.head"
    seq, _digest = head.read_text().split()
    db = sqlite3.connect(settings.store_path)
    older = db.execute("SELECT hash FROM audit WHERE seq=?", (int(seq) - 1,)).fetchone()[0]
    db.close()
    head.write_text(f"{int(seq) - 1} {older}\n")  # the head one record behind, on the chain
    assert check_trail(settings.data) is None
    with Station(settings, clock=FakeClock()) as station:
        station.audit.record("mode", ANA, "rest", {"mode": "stopped"})
        assert station.audit.flush() and station.audit.problem is None
        assert station.audit.verify().ok


# ---------------------------------------------------------------------- a full disk


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 3 MiB file system of its own (tmpfs), for a disk that really fills."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small file system needs root (CI runs as root)")
    mount = tmp_path / "disk"
    mount.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mount)], check=True)
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def _fill(folder: Path) -> Path:
    filler = folder / "filler"
    with open(filler, "wb", buffering=0) as file, contextlib.suppress(OSError):
        while True:
            file.write(b"\0" * 4096)
    return filler


def test_a_full_disk_refuses_commands_and_keeps_the_estop(
    small_disk: Path, make_settings: Callable[..., Settings]
) -> None:
    settings = make_settings(data=small_disk / "data")
    with (
        Station(settings, clock=FakeClock()) as station,
        signed_in_client(station, "operator", name="ana") as ana,
    ):
        assert ana.put("/api/v1/mode", json={"mode": "teleop"}).status_code == 200
        station.audit.flush()
        stored = len(station.audit.query(limit=1000, requests=True))
        station.access.add_user("bo", "viewer", "correct horse battery")
        before = station.controller.state.joint_targets.copy()
        filler = _fill(small_disk)
        response = ana.put("/api/v1/joints", json={"angles_deg": {"stage1_pitch": 20.0}})
        assert_problem(response, 503, "cannot record")
        # What else needs the disk says so (503), never a 500: a sign-in's new session.
        login = ana.post("/login", data={"user": "bo", "password": "correct horse battery"})
        assert_problem(login, 503, "disk is full")
        station.controller.run_ticks(50)
        assert (station.controller.state.joint_targets == before).all()  # nothing moved
        assert station.status == "degraded"
        # The e-stop acts at once; its record waits for the disk.
        assert ana.post("/api/v1/estop").status_code == 200
        station.controller.run_ticks(2)
        assert station.controller.state.estopped
        assert station.audit.unstored >= 1
        filler.unlink()
        assert station.audit.flush(10.0)
        assert station.audit.problem is None and station.status != "degraded"
        records = station.audit.query(limit=1000, requests=True)
        kinds = [(r.kind, r.outcome) for r in records[: len(records) - stored]]
        assert ("estop", "accepted") in kinds and ("joints", "refused") in kinds
        assert ("joints", "requested") not in kinds  # never stored: it never ran
        assert station.audit.verify().ok


def test_a_full_disk_ends_a_job_as_it_ended(
    small_disk: Path, make_settings: Callable[..., Settings]
) -> None:
    from app.jobs import JobRecord, JobStore

    store = JobStore(small_disk / "jobs.sqlite3")
    store.insert(JobRecord("j1", "t", "running", {}, 1.0))
    filler = _fill(small_disk)
    store.update(JobRecord("j1", "t", "failed", {}, 1.0, error="No space left on device"))
    assert store.problem is not None
    assert store.get("j1").status == "failed"  # shown as it is, not "running"
    assert [r.status for r in store.records()] == ["failed"]
    assert store.records(status="running") == []
    filler.unlink()
    store.update(store.get("j1"))
    assert store.problem is None
    store.close()
    again = JobStore(small_disk / "jobs.sqlite3")
    assert again.get("j1").status == "failed"
    again.close()


# ---------------------------------------------------------------------- emma serve


@pytest.mark.parametrize("damage", ["page", "jobs"])
def test_serve_refuses_a_damaged_store_with_exit_2(
    damage: str,
    make_settings: Callable[..., Settings],
    committed_tables: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    settings = make_settings()
    _recorded(settings)
    if damage == "page":
        path = settings.store_path
        data = bytearray(path.read_bytes())
        data[4096 : 4096 + 64] = b"\xff" * 64  # page 2 overwritten
        path.write_bytes(bytes(data))
        for wal in settings.data.glob("station.sqlite3-*"):
            wal.unlink()
    else:
        (settings.data / "jobs.sqlite3").write_bytes(b"")
    monkeypatch.setenv("EMMA_TABLES_DIR", str(committed_tables))
    assert main(["serve", "--no-ui", "--data", str(settings.data), "--port", "0"]) == 2
    said = capsys.readouterr().err
    assert ("damaged" in said or "is empty" in said) and "Traceback" not in said, said


def test_the_data_folder_is_the_stations_own(make_settings: Callable[..., Settings]) -> None:
    settings = make_settings()
    _recorded(settings)
    assert settings.data.stat().st_mode & 0o777 == 0o700
    for name in ("station.sqlite3", "session.key", "audit.head", "jobs.sqlite3"):
        path = settings.data / name
        if path.exists():
            assert path.stat().st_mode & 0o077 == 0, f"{name} is readable by others"


def test_a_trail_reopened_by_the_command_line_goes_on(tmp_path: Path) -> None:
    trail = AuditTrail(tmp_path)
    trail.append("users", ANA, "cli", {"action": "add"}, outcome="requested")
    trail.record("users", ANA, "cli", {"action": "add", "request": 1})
    assert trail.flush()
    trail.close()
    again = AuditTrail(tmp_path)
    again.record("mode", ANA, "cli", {"mode": "stopped"})
    assert again.flush() and again.verify().ok and again.verify().records == 3
    again.close()
