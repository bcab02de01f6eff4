"""Training jobs: records in SQLite, training in worker processes, progress and cancel.

Policy (documented in README.md, section "Architecture", "Station"):

- At most `settings.max_running_jobs` jobs train at once (default 1), each in its own
  spawned process; further jobs wait in a FIFO queue of at most `settings.max_queued_jobs`;
  beyond that, `submit` raises `JobQueueFullError` (HTTP 409).
- A grid of more than `settings.max_grid_nodes` nodes raises `GridTooLargeError` (422).
- Cancel: a queued job is cancelled at once; a running one is asked through the trainer's
  `cancel()` poll (between passes) and terminated if it has not stopped within
  `settings.cancel_grace_s`. Cancelling a finished job raises `JobFinishedError` (409),
  except that cancelling a cancelled job is a no-op.
- At start, records still `running` or `queued` (the previous server died) become
  `interrupted`. Workers also stop themselves when their parent process disappears.
- A finished job's table is written atomically by `emma.tables.table.save_table` into
  `<data>/tables/<name>.npz` and is then listed by the table registry.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import multiprocessing
import os
import queue
import sqlite3
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

from app.errors import (
    DamagedStoreError,
    DataFolderInUseError,
    DiskFullError,
    GridTooLargeError,
    InvalidJobError,
    JobFinishedError,
    JobQueueFullError,
    StationError,
    TableNameTakenError,
    UnknownJobError,
)
from app.listeners import Listeners
from app.tables import TableRegistry, check_table_name
from app.worker import backend_from_spec, grid_from_spec, planned_node_count, run_training_job
from emma.training.tiles import DEFAULT_TILE_NODES

if TYPE_CHECKING:
    from app.settings import Settings
    from app.worlds import WorldArchive
    from emma.arm.model import Model

log = logging.getLogger(__name__)

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled", "interrupted"]
JOB_STATUSES: tuple[JobStatus, ...] = (
    "queued",
    "running",
    "succeeded",
    "failed",
    "cancelled",
    "interrupted",
)
ACTIVE_STATUSES: frozenset[str] = frozenset({"queued", "running"})
FINISHED_STATUSES: frozenset[str] = frozenset(JOB_STATUSES) - ACTIVE_STATUSES


DEFAULT_PLANE_GRID: dict[str, Any] = {
    "kind": "plane",
    "x_range_ft": [15.0, 36.0],
    "z_range_ft": [1.0, 29.0],
    "spacing_ft": 1.0,
}
DEFAULT_SPEC: dict[str, Any] = {
    "grid": DEFAULT_PLANE_GRID,
    "profile": "default",
    "seed": 0,
    "settings": {},
    "from_table": None,
    "backend": {"kind": "local", "workers": None},
    "tile_nodes": DEFAULT_TILE_NODES,
}
"""A job spec's defaults (every field but `name`); the grid is the SPEC's default grid."""
GRID_DEFAULTS: dict[str, dict[str, Any]] = {
    "plane": DEFAULT_PLANE_GRID,
    "dome": {"kind": "dome", "spacing_ft": 1.0},
    "volume": {"kind": "volume", "r_range_ft": [15.0, 36.0], "z_range_ft": [1.0, 29.0],
               "spacing_ft": 2.0},
}  # fmt: skip
"""Each grid kind's fields and their defaults."""


@dataclass(frozen=True)
class JobRecord:
    """One training job as stored. Times are POSIX seconds; `spec` is the request as data."""

    id: str
    name: str
    status: JobStatus
    spec: dict[str, Any]
    created_at: float
    started_at: float | None = None
    finished_at: float | None = None
    progress: dict[str, Any] | None = None
    table: str | None = None
    error: str | None = None
    cancel_requested: bool = False

    @property
    def finished(self) -> bool:
        return self.status in FINISHED_STATUSES


_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    name TEXT NOT NULL,
    status TEXT NOT NULL,
    spec TEXT NOT NULL,
    created_at REAL NOT NULL,
    started_at REAL,
    finished_at REAL,
    progress TEXT,
    table_name TEXT,
    error TEXT,
    cancel_requested INTEGER NOT NULL DEFAULT 0
)
"""
_COLUMNS = (
    "id, name, status, spec, created_at, started_at, finished_at, progress, table_name, "
    "error, cancel_requested"
)


class JobStore:
    """Job records in one SQLite file (WAL journal), safe to use from several threads."""

    def __init__(self, path: Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._lock = threading.Lock()
        self._waiting: dict[str, JobRecord] = {}
        self.problem: str | None = None
        """Why job records cannot be stored now (None: they are)."""
        if path.exists() and path.stat().st_size == 0:
            # SQLite would take an empty file for a new store: the history would be gone
            # without a word.
            raise DamagedStoreError(
                f"the job store {path} is empty (0 bytes): its job history is gone; start "
                "with --reset-jobs to move it aside (it is kept, renamed) and begin a new one"
            )
        try:
            self._db = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.execute("PRAGMA busy_timeout=5000")
            self._db.execute(_SCHEMA)
            self._db.execute("SELECT count(*) FROM jobs").fetchone()
        except sqlite3.DatabaseError as error:
            raise DamagedStoreError(
                f"the job store {path} is damaged ({error}): start with --reset-jobs to move "
                "it aside (it is kept, renamed) and begin a new one"
            ) from None

    def close(self) -> None:
        with self._lock:
            self._write_waiting()
            if self._waiting:
                log.error("job store closed with %d records not stored", len(self._waiting))
            self._db.close()

    def insert(self, record: JobRecord) -> None:
        """Store a new job (`DiskFullError` when the store cannot take it: no job then)."""
        with self._lock:
            try:
                self._db.execute(
                    f"INSERT INTO jobs ({_COLUMNS}) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    _row(record),
                )
            except sqlite3.OperationalError as error:
                raise DiskFullError(f"the job store cannot take a new job: {error}") from None

    def update(self, record: JobRecord) -> None:
        """Store a job's new state. One the store cannot take (a full disk) is kept here,
        shown by `get` and `records` as it is, and stored as soon as the store takes it:
        a job never shows "running" after it has ended."""
        with self._lock:
            self._waiting[record.id] = record
            self._write_waiting()

    def _write_waiting(self) -> None:
        for job_id, record in list(self._waiting.items()):
            try:
                self._db.execute(
                    "UPDATE jobs SET name=?, status=?, spec=?, created_at=?, started_at=?, "
                    "finished_at=?, progress=?, table_name=?, error=?, cancel_requested=? "
                    "WHERE id=?",
                    (*_row(record)[1:], record.id),
                )
            except sqlite3.OperationalError as error:
                if self.problem is None:
                    log.error("job records cannot be stored: %s", error)
                self.problem = f"the job store cannot record: {error}"
                return
            del self._waiting[job_id]
        self.problem = None

    def get(self, job_id: str) -> JobRecord | None:
        with self._lock:
            waiting = self._waiting.get(job_id)
            if waiting is not None:
                return waiting
            row = self._db.execute(f"SELECT {_COLUMNS} FROM jobs WHERE id=?", (job_id,)).fetchone()
        return None if row is None else _record(row)

    def records(self, *, status: str | None = None, limit: int = 100) -> list[JobRecord]:
        """Newest first."""
        query = f"SELECT {_COLUMNS} FROM jobs"
        args: tuple[Any, ...] = ()
        if status is not None:
            query += " WHERE status=?"
            args = (status,)
        query += " ORDER BY seq DESC LIMIT ?"
        with self._lock:
            if self._waiting:
                self._write_waiting()
            rows = self._db.execute(query, (*args, limit)).fetchall()
            waiting = dict(self._waiting)
        found = [waiting.get(r.id, r) for r in (_record(row) for row in rows)]
        shown = {r.id for r in found}
        found += [r for r in waiting.values() if r.id not in shown]
        found.sort(key=lambda r: r.created_at, reverse=True)
        return [r for r in found if status is None or r.status == status][:limit]

    def mark_interrupted(self, message: str) -> list[str]:
        """Every queued or running record becomes interrupted; returns their ids."""
        now = time.time()
        with self._lock:
            rows = self._db.execute(
                "SELECT id FROM jobs WHERE status IN ('queued', 'running')"
            ).fetchall()
            self._db.execute(
                "UPDATE jobs SET status='interrupted', finished_at=?, error=? "
                "WHERE status IN ('queued', 'running')",
                (now, message),
            )
        return [row[0] for row in rows]


def _row(record: JobRecord) -> tuple[Any, ...]:
    return (
        record.id,
        record.name,
        record.status,
        json.dumps(record.spec),
        record.created_at,
        record.started_at,
        record.finished_at,
        None if record.progress is None else json.dumps(record.progress),
        record.table,
        record.error,
        int(record.cancel_requested),
    )


def _record(row: tuple[Any, ...]) -> JobRecord:
    return JobRecord(
        id=row[0],
        name=row[1],
        status=row[2],
        spec=json.loads(row[3]),
        created_at=row[4],
        started_at=row[5],
        finished_at=row[6],
        progress=None if row[7] is None else json.loads(row[7]),
        table=row[8],
        error=row[9],
        cancel_requested=bool(row[10]),
    )


@dataclass
class _Worker:
    """A running job's process and the channels to it."""

    process: Any
    events: Any
    cancel: Any
    cancel_deadline: float | None = None
    monitor: threading.Thread | None = field(default=None, repr=False)


JobListener = Callable[[JobRecord], None]


class JobRunner:
    """Queues training jobs, runs them in worker processes and records every change.

    model: the running model (sent to the workers); tables: where results are written.
    """

    def __init__(self, settings: Settings, *, model: Model, tables: TableRegistry) -> None:
        self.settings = settings
        self.model = model
        self.tables = tables
        self.worlds: WorldArchive | None = None
        """Where the worlds of tables to retrain are found (set by the station)."""
        # One station per data folder: a second one would mark the first one's running
        # jobs interrupted. The lock goes with the process, however it ends.
        self._folder_lock = _lock_folder(Path(settings.data))
        self.store = JobStore(settings.jobs_db)
        self._context = multiprocessing.get_context("spawn")
        self._lock = threading.RLock()
        self._workers: dict[str, _Worker] = {}
        self._listeners: Listeners[JobRecord] = Listeners("job")
        self._closed = False
        self.interrupted_at_start = self.store.mark_interrupted(
            "the server stopped while this job was queued or running"
        )

    # ------------------------------------------------------------------ queries

    def get(self, job_id: str) -> JobRecord:
        record = self.store.get(job_id)
        if record is None:
            raise UnknownJobError(f"no training job with id {job_id!r}")
        return record

    def records(self, *, status: str | None = None, limit: int = 100) -> list[JobRecord]:
        return self.store.records(status=status, limit=limit)

    def subscribe(self, listener: JobListener) -> Callable[[], None]:
        """Call `listener(record)` on every change of any job (from runner threads)."""
        return self._listeners.subscribe(listener)

    # ------------------------------------------------------------------ commands

    def validate(self, spec: dict[str, Any]) -> dict[str, Any]:
        """Check a job spec without queueing it; returns it with its defaults filled in.

        spec: {"name": table name, "grid": {"kind": "plane", "x_range_ft", "z_range_ft",
        "spacing_ft"} or {"kind": "dome", "spacing_ft"} or {"kind": "volume", "r_range_ft",
        "z_range_ft", "spacing_ft"}, "profile": "default", "seed": 0, "settings":
        {TrainerSettings fields}, "from_table": a volume table to retrain incrementally for
        the running world, or None}; all but the name have defaults. Raises the named error
        that says why not.
        """
        from emma.errors import EmmaError

        unknown = set(spec) - set(DEFAULT_SPEC) - {"name"}
        if unknown:
            raise InvalidJobError(
                f"unknown job fields {sorted(unknown)}; allowed: name, {', '.join(DEFAULT_SPEC)}"
            )
        full = {**DEFAULT_SPEC, **spec}
        check_table_name(full.get("name"))  # type: ignore[arg-type]
        full["backend"] = self._backend(full["backend"])
        if full["from_table"] is not None:
            # The grid is the old table's: shown, not built.
            full["grid"] = self._retrain_source(full["from_table"])[2]
            try:
                _check_trainer_inputs(full)
            except (EmmaError, ValueError, TypeError, KeyError) as error:
                raise InvalidJobError(str(error)) from None
            return full
        grid = full["grid"] if isinstance(full["grid"], dict) else None
        kind = None if grid is None else grid.get("kind")
        if grid is None or kind not in GRID_DEFAULTS:
            raise InvalidJobError(
                "grid must be {'kind': 'plane' | 'dome' | 'volume', 'spacing_ft': ...}"
            )
        defaults = GRID_DEFAULTS[kind]
        grid = {**defaults, **{k: v for k, v in grid.items() if k in defaults}}
        full["grid"] = grid
        try:
            nodes = planned_node_count(grid)
        except (KeyError, TypeError, ValueError, ZeroDivisionError, OverflowError) as error:
            raise InvalidJobError(f"grid spec is incomplete or invalid: {error}") from None
        if nodes > self.settings.max_grid_nodes:
            raise GridTooLargeError(
                f"the grid has {nodes} nodes; this station trains at most "
                f"{self.settings.max_grid_nodes} (use a larger spacing_ft or smaller ranges)"
            )
        try:
            built = grid_from_spec(self.model, grid)
            _check_trainer_inputs(full)
        except (EmmaError, ValueError, TypeError, KeyError) as error:
            raise InvalidJobError(str(error)) from None
        if built.n_inside == 0:
            raise InvalidJobError("the grid has no node inside the tank; move its ranges")
        return full

    def _backend(self, asked: Any) -> dict[str, Any]:
        """The job's backend with the station's Ray cluster filled in (a request never
        names one: the station's configuration does, or Ray is refused)."""
        from emma.errors import EmmaError

        backend = {**DEFAULT_SPEC["backend"], **(asked if isinstance(asked, dict) else {})}
        if backend.get("kind") == "ray":
            address = self.settings.ray_address
            if address is None:
                raise InvalidJobError(
                    "this station has no Ray cluster: start it with EMMA_RAY_ADDRESS "
                    "('auto', 'ray://host:port', or 'local'); allowed backends: local, inline"
                )
            backend["address"] = None if address == "local" else address
        try:
            backend_from_spec({"backend": backend})
        except (EmmaError, ValueError, TypeError) as error:
            raise InvalidJobError(str(error)) from None
        return backend

    def _retrain_source(self, name: str) -> tuple[Model, Path, dict[str, Any]]:
        """For retraining table `name`: the model of the world it was trained in, its file
        and its grid spec; `InvalidJobError` when it cannot be retrained here."""
        from emma.errors import EmmaError
        from emma.tables.table import read_table_meta

        entry = self.tables.entry(name)
        try:
            meta = read_table_meta(entry.path)
        except EmmaError as error:
            raise InvalidJobError(f"table {name!r} cannot be read: {error}") from None
        grid = meta.get("grid") or {}
        if grid.get("kind") != "volume":
            raise InvalidJobError(
                f"table {name!r} is a {grid.get('kind')} table; incremental retraining "
                "(from_table) is for volume tables: train a volume grid for this world"
            )
        world_hash = str(meta.get("world_hash") or "")
        world = None if self.worlds is None else self.worlds.find(world_hash)
        if world is None:
            raise InvalidJobError(
                f"table {name!r} was trained in a world this station has not run (hash "
                f"{world_hash[:12]}...): retrain it with emma train --from-table "
                "--from-world, or train a volume grid for this world"
            )
        shown = {"kind": "volume", "from_table": name, "nodes": grid.get("n_inside")}
        return world.model(self.model), entry.path, shown

    def submit(self, spec: dict[str, Any]) -> JobRecord:
        """Queue a job (and start it if a slot is free). Returns its record."""
        spec = self.validate(spec)
        with self._lock:
            if self._closed:
                raise JobQueueFullError("the station is shutting down; no new jobs")
            name = spec["name"]
            self.tables.new_table_path(name)  # raises if the table exists
            active = self._active_records()
            if any(r.name == name for r in active):
                raise TableNameTakenError(
                    f"a queued or running job will write table {name!r}; choose another name"
                )
            queued = sum(r.status == "queued" for r in active)
            running = len(self._workers)
            if running >= self.settings.max_running_jobs and (
                queued >= self.settings.max_queued_jobs
            ):
                raise JobQueueFullError(
                    f"{running} job(s) running and {queued} queued, the most this station "
                    f"allows ({self.settings.max_running_jobs} running, "
                    f"{self.settings.max_queued_jobs} queued); try again later"
                )
            record = JobRecord(
                id=uuid.uuid4().hex, name=name, status="queued", spec=spec, created_at=time.time()
            )
            self.store.insert(record)
        self._notify(record)
        self._dispatch()
        return self.get(record.id)

    def cancel(self, job_id: str) -> JobRecord:
        """Cancel a queued or running job; see the module docstring for the rules."""
        with self._lock:
            record = self.get(job_id)
            if record.status == "cancelled":
                return record
            if record.finished:
                raise JobFinishedError(
                    f"job {job_id} has already finished ({record.status}); only queued or "
                    "running jobs can be cancelled"
                )
            worker = self._workers.get(job_id)
            if worker is None:
                record = replace(
                    record,
                    status="cancelled",
                    cancel_requested=True,
                    finished_at=time.time(),
                    error="cancelled before it started",
                )
                self.store.update(record)
            else:
                worker.cancel.set()
                worker.cancel_deadline = time.monotonic() + self.settings.cancel_grace_s
                record = replace(record, cancel_requested=True)
                self.store.update(record)
        self._notify(record)
        return record

    def close(self, *, timeout_s: float | None = None) -> None:
        """Cancel every queued and running job (recorded as cancelled) and wait for them."""
        with self._lock:
            self._closed = True
            pending = self._active_records()
        for record in pending:
            with contextlib.suppress(JobFinishedError, UnknownJobError):
                self.cancel(record.id)
        deadline = time.monotonic() + (
            self.settings.cancel_grace_s + 2.0 if timeout_s is None else timeout_s
        )
        for worker in list(self._workers.values()):
            if worker.monitor is not None:
                worker.monitor.join(max(0.0, deadline - time.monotonic()))
        for worker in list(self._workers.values()):
            if worker.process.is_alive():
                worker.process.terminate()
            if worker.monitor is not None:
                worker.monitor.join(2.0)
        self.store.close()
        self._folder_lock.close()

    @property
    def running_count(self) -> int:
        with self._lock:
            return len(self._workers)

    # ------------------------------------------------------------------ internals

    def _active_records(self) -> list[JobRecord]:
        """Queued and running records, newest first."""
        return [
            r
            for status in ("running", "queued")
            for r in self.store.records(status=status, limit=10_000)
        ]

    def _notify(self, record: JobRecord) -> None:
        self._listeners.notify(record)

    def _dispatch(self) -> None:
        """Start queued jobs, oldest first, while slots are free."""
        started: list[JobRecord] = []
        with self._lock:
            if self._closed:
                return
            queued = [r for r in reversed(self.store.records(status="queued", limit=10_000))]
            for record in queued:
                if len(self._workers) >= self.settings.max_running_jobs:
                    break
                started.append(self._start(record))
        for record in started:
            self._notify(record)

    def _start(self, record: JobRecord) -> JobRecord:
        path = self.tables.trained_dir / f"{record.name}.npz"
        events = self._context.Queue()
        cancel = self._context.Event()
        old = None
        if record.spec.get("from_table") is not None:
            try:
                old_model, old_path, _ = self._retrain_source(record.spec["from_table"])
            except StationError as error:  # the table went while the job was queued
                record = replace(record, status="failed", finished_at=time.time(), error=str(error))
                self.store.update(record)
                return record
            old = (old_model, str(old_path))
        process = self._context.Process(
            target=run_training_job,
            args=(self.model, record.spec, str(path), events, cancel, os.getpid(), old),
            name=f"emma-train-{record.name}",
            # Not a daemon: a job's tiles run in processes of its own (emma.training.backends); it
            # is terminated by cancel and close, and ends itself when the station is gone.
            daemon=False,
        )
        process.start()
        worker = _Worker(process=process, events=events, cancel=cancel)
        self._workers[record.id] = worker
        record = replace(record, status="running", started_at=time.time())
        self.store.update(record)
        worker.monitor = threading.Thread(
            target=self._monitor, args=(record.id, worker), name=f"emma-job-{record.id[:8]}"
        )
        worker.monitor.daemon = True
        worker.monitor.start()
        return record

    def _monitor(self, job_id: str, worker: _Worker) -> None:
        """Follow one worker until it ends; record progress and the outcome."""
        outcome: tuple[str, dict[str, Any]] | None = None
        while outcome is None:
            try:
                kind, payload = worker.events.get(timeout=0.1)
            except queue.Empty:
                if worker.cancel_deadline is not None and time.monotonic() > worker.cancel_deadline:
                    worker.process.terminate()
                    outcome = ("cancelled", {"message": "terminated after the cancel grace"})
                elif not worker.process.is_alive():
                    # One more look: the last message may still be in the pipe.
                    try:
                        kind, payload = worker.events.get(timeout=0.5)
                    except queue.Empty:
                        code = worker.process.exitcode
                        outcome = (
                            ("cancelled", {"message": "cancelled"})
                            if worker.cancel.is_set()
                            else ("failed", {"message": f"the worker exited with code {code}"})
                        )
                        break
                else:
                    continue
            if outcome is not None:
                break
            if kind == "progress":
                with self._lock:  # read-modify-write against cancel() in a request thread
                    record = replace(self.get(job_id), progress=payload)
                    self.store.update(record)
                self._notify(record)
            else:
                outcome = (kind, payload)
        worker.process.join(5.0)
        kind, payload = outcome
        now = time.time()
        with self._lock:
            record = self.get(job_id)
            if kind == "succeeded":
                progress = record.progress
                if "retrain" in payload:  # what incremental retraining did
                    progress = {**(progress or {}), "retrain": payload["retrain"]}
                record = replace(
                    record,
                    status="succeeded",
                    finished_at=now,
                    table=record.name,
                    progress=progress,
                )
            else:
                status: JobStatus = "cancelled" if kind == "cancelled" else "failed"
                record = replace(
                    record, status=status, finished_at=now, error=payload.get("message")
                )
            self._workers.pop(job_id, None)
            self.store.update(record)
        self._notify(record)
        self._dispatch()


def _lock_folder(folder: Path) -> IO[str]:
    """Hold an exclusive lock on `folder/.station.lock`; `DataFolderInUseError` if taken."""
    folder.mkdir(parents=True, exist_ok=True)
    handle = (folder / ".station.lock").open("a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.seek(0)
        owner = handle.read().strip() or "another process"
        handle.close()
        raise DataFolderInUseError(
            f"the data folder {folder} is in use by another station ({owner}); stop it or "
            "choose another folder (--data or EMMA_DATA)"
        ) from None
    handle.truncate(0)
    handle.write(f"pid {os.getpid()}\n")
    handle.flush()
    return handle


def _check_trainer_inputs(spec: dict[str, Any]) -> None:
    """Raise if the trainer would refuse the spec's settings or profile."""
    from emma.training.profiles import get_profile
    from emma.training.trainer import TrainerSettings

    get_profile(spec.get("profile", "default"))
    TrainerSettings.from_dict(spec.get("settings") or {})


def reset_job_store(path: Path) -> Path | None:
    """Move a (damaged) job store and its WAL files aside; returns the kept copy's path."""
    from app.data_folder import move_aside

    return move_aside(path)
