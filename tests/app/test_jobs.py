"""The job store and runner below the API: SQLite in WAL mode, interrupted records, one
station per data folder, listeners."""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from pathlib import Path

import pytest

from app.errors import DataFolderInUseError, StationError
from app.jobs import JobRecord, JobStore
from app.settings import Settings
from app.station import Station


def test_store_uses_wal_and_keeps_records(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.sqlite3")
    record = JobRecord(id="j1", name="t", status="queued", spec={"a": 1}, created_at=1.0)
    store.insert(record)
    store.close()
    db = sqlite3.connect(tmp_path / "jobs.sqlite3")
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    db.close()
    store = JobStore(tmp_path / "jobs.sqlite3")
    assert store.get("j1") == record
    assert store.get("nope") is None
    store.close()


def test_queued_and_running_records_become_interrupted(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.sqlite3")
    for i, status in enumerate(("queued", "running", "succeeded", "failed")):
        store.insert(
            JobRecord(id=f"j{i}", name=f"t{i}", status=status, spec={}, created_at=float(i))  # type: ignore[arg-type]
        )
    assert sorted(store.mark_interrupted("server died")) == ["j0", "j1"]
    statuses = {r.id: r.status for r in store.records()}
    assert statuses == {"j0": "interrupted", "j1": "interrupted", "j2": "succeeded", "j3": "failed"}
    assert store.get("j1").error == "server died"  # type: ignore[union-attr]
    store.close()


def test_one_station_per_data_folder(make_settings: Callable[..., Settings]) -> None:
    settings = make_settings()
    with Station(settings), pytest.raises(DataFolderInUseError, match="in use"):
        Station(settings)
    with Station(settings):
        pass


def test_a_spec_gets_its_defaults_and_bad_ones_are_named(station: Station) -> None:
    full = station.jobs.validate({"name": "x", "grid": {"kind": "plane", "spacing_ft": 7}})
    assert full["profile"] == "default" and full["seed"] == 0 and full["settings"] == {}
    assert full["grid"]["x_range_ft"] == [15.0, 36.0]
    for bad in (
        {"grid": {"kind": "plane", "spacing_ft": 7}},
        {"name": "x", "grid": "plane"},
        {"name": "x", "grid": {"kind": "plane", "spacing_ft": "wide"}},
        {"name": "x", "colour": "red"},
    ):
        with pytest.raises(StationError):
            station.jobs.validate(bad)
