"""The audit trail: every command, its outcome, every sign-in, one record each, chained.

Each record holds its time (UTC), the user and role, the client (a browser id, a token
id), the source (ui, rest, cli), the kind (`mode`, `target`, `estop`, `sign-in`, ...), the
command's parameters, and its outcome with the reason. Records are append-only and
chained: each stores the SHA-256 of the previous record's hash and its own canonical
JSON, and the chain's head (last sequence number and hash) is also written to
`<data>/audit.head`, so `verify` finds an edited record, a deleted one, and a deleted
tail.

A command is written ahead: its record `requested` is stored before it runs (`append`:
if the store cannot take it, a full disk say, the command is refused and nothing moves),
and its outcome (`accepted` or `refused`, with `params.request` naming the request's
sequence number) is queued after. Records are never dropped: what the store does not take
waits and is stored as soon as it can be. The head is only ever moved by the writer that
just stored the records it names, and the chain's end must equal it before anything is
written: a trail trimmed or edited outside the station is not written to, and a station
does not start on it (`AuditDamagedError`) until an admin acknowledges what was found
(`acknowledge`, itself recorded). The e-stop is sent first and recorded after, always.

    trail = AuditTrail(data)                     # <data>/station.sqlite3, audit.head
    seq = trail.append("mode", actor, "rest", {"mode": "teleop"}, outcome="requested")
    trail.record("mode", actor, "rest", {"mode": "teleop", "request": seq})
    trail.flush(); trail.verify()                # Verification(ok=True, records=2, ...)
"""

from __future__ import annotations

import contextlib
import csv
import errno
import fcntl
import hashlib
import io
import json
import logging
import os
import queue
import sqlite3
import threading
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, ClassVar, Literal

from app.access.roles import Identity
from app.errors import DamagedStoreError, StationError

log = logging.getLogger(__name__)

Source = Literal["ui", "rest", "cli", "station"]
Outcome = Literal["requested", "accepted", "refused"]
GENESIS = "0" * 64
"""The "previous hash" of the first record."""
BATCH = 256
"""Records written per transaction at most."""
RETRY_S = 1.0
"""Records the store did not take are tried again this often."""

_SCHEMA = """CREATE TABLE IF NOT EXISTS audit (
    seq INTEGER PRIMARY KEY, at TEXT NOT NULL, user TEXT, role TEXT, client TEXT,
    source TEXT NOT NULL, kind TEXT NOT NULL, params TEXT NOT NULL, outcome TEXT NOT NULL,
    reason TEXT, prev TEXT NOT NULL, hash TEXT NOT NULL)"""
_REQUEST_INDEX = (
    "CREATE INDEX IF NOT EXISTS audit_request ON audit(json_extract(params, '$.request'))"
)
_ANSWERED = (
    "(outcome != 'requested' OR NOT EXISTS (SELECT 1 FROM audit AS o "
    "WHERE json_extract(o.params, '$.request') = audit.seq))"
)
"""A record that is not a request whose outcome follows (one row per command)."""
_FIELDS = ("seq", "at", "user", "role", "client", "source", "kind", "params", "outcome", "reason")


@dataclass(frozen=True)
class AuditRecord:
    """One record as stored (params as a dict)."""

    seq: int
    at: str
    user: str | None
    role: str | None
    client: str | None
    source: str
    kind: str
    params: dict[str, Any]
    outcome: str
    reason: str | None
    prev: str
    hash: str


@dataclass(frozen=True)
class Verification:
    """What `verify` found: ok, how many records, and the first problem (or None)."""

    ok: bool
    records: int
    problem: str | None = None
    first_bad_seq: int | None = None


def _canonical(fields: dict[str, Any]) -> bytes:
    return json.dumps(fields, sort_keys=True, separators=(",", ":"), default=str).encode()


def chain_hash(prev: str, fields: dict[str, Any]) -> str:
    """The hash of a record: SHA-256 of the previous hash and its fields (canonical JSON)."""
    return hashlib.sha256(prev.encode() + _canonical(fields)).hexdigest()


class AuditUnavailableError(StationError):
    """A command refused because its record cannot be stored now (a full disk, a trail
    changed outside the station): nothing it would have done was done."""

    status = 503
    slug = "audit-unavailable"
    title = "Audit trail unavailable"
    headers: ClassVar[dict[str, str]] = {"Retry-After": "5"}


class AuditDamagedError(StationError):
    """At start: the trail is not what the station left (trimmed, edited, head missing, an
    empty store in a folder that held one). The station does not start on it unless an
    admin acknowledges what was found (`emma serve --accept-audit-damage`)."""

    status = 500
    slug = "audit-damaged"
    title = "Audit trail damaged"


class _Pending:
    """A record waiting to be stored; a synchronous one has a waiter."""

    __slots__ = ("error", "event", "fields", "seq")

    def __init__(self, fields: dict[str, Any], waited: bool) -> None:
        self.fields = fields
        self.event: threading.Event | None = threading.Event() if waited else None
        self.seq: int | None = None
        self.error: str | None = None


class AuditTrail:
    """The station's audit trail: `record` from any thread (queued), `append` when the
    caller must know the record is stored before it goes on; one writer thread stores.

    Records are never dropped: one that cannot be stored (a full disk) waits, with those
    after it, and is stored as soon as the store takes it (tried every second); meanwhile
    `problem` says why, and `append` refuses. The chain's end is checked against the head
    file before every write: a trail trimmed or edited outside the station is not written
    to (and `problem` says so) until an admin acknowledges it.
    """

    def __init__(self, data: Path) -> None:
        data = Path(data)
        data.mkdir(parents=True, exist_ok=True)
        self.path = data / "station.sqlite3"
        self.head_path = data / "audit.head"
        self._lock_path = data / "audit.lock"
        try:
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA busy_timeout=5000")
            self._db.execute(_SCHEMA)
            self._db.execute(_REQUEST_INDEX)
        except sqlite3.DatabaseError as error:
            raise DamagedStoreError(
                f"the station store {self.path} (users, tokens, the audit trail) cannot be "
                f"read ({error}): restore it from a backup, or move it aside by hand and "
                "start with --accept-audit-damage to begin a new trail"
            ) from None
        self._lock = threading.Lock()
        self._queue: queue.SimpleQueue[_Pending | None] = queue.SimpleQueue()
        self._written = threading.Condition()
        self._pending = 0
        self._unstored: list[_Pending] = []
        self._problem: str | None = None
        self._head_due: tuple[int, str] | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._write, name="emma-audit", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ recording

    def _fields(
        self,
        kind: str,
        actor: Identity,
        source: Source,
        params: dict[str, Any] | None,
        outcome: Outcome,
        reason: str | None,
    ) -> dict[str, Any]:
        return {
            "at": datetime.now(UTC).isoformat(timespec="microseconds"),
            "user": actor.user,
            "role": actor.role,
            "client": actor.client,
            "source": source,
            "kind": kind,
            "params": json.loads(_canonical(params or {})),  # JSON-safe, ASCII
            "outcome": outcome,
            "reason": reason,
        }

    def record(
        self,
        kind: str,
        actor: Identity,
        source: Source,
        params: dict[str, Any] | None = None,
        *,
        outcome: Outcome = "accepted",
        reason: str | None = None,
    ) -> None:
        """Queue one record (never blocks: the writer thread stores it, as soon as the
        store takes it)."""
        if self._closed:
            log.warning("audit trail closed: %s by %s not recorded", kind, actor.describe())
            return
        self._enqueue(self._fields(kind, actor, source, params, outcome, reason), waited=False)

    def append(
        self,
        kind: str,
        actor: Identity,
        source: Source,
        params: dict[str, Any] | None = None,
        *,
        outcome: Outcome = "accepted",
        reason: str | None = None,
        timeout_s: float = 5.0,
    ) -> int:
        """Store one record before returning (its sequence number); `AuditUnavailableError`
        when it cannot be stored now (then it is not stored at all)."""
        problem = self._problem
        if problem is not None or self._closed:
            raise AuditUnavailableError(
                f"the audit trail cannot record now ({problem or 'it is closed'}): refused "
                "until it can; the e-stop always acts"
            )
        item = self._enqueue(self._fields(kind, actor, source, params, outcome, reason), True)
        assert item.event is not None
        if not item.event.wait(timeout_s):
            item.error = item.error or f"not stored within {timeout_s:g} s"
        if item.seq is None:
            raise AuditUnavailableError(
                f"the audit trail cannot record now ({item.error}): refused until it can; "
                "the e-stop always acts"
            )
        return item.seq

    def _enqueue(self, fields: dict[str, Any], waited: bool) -> _Pending:
        item = _Pending(fields, waited)
        with self._written:
            self._pending += 1
        self._queue.put(item)
        return item

    @property
    def problem(self) -> str | None:
        """Why records cannot be stored now (None: they are)."""
        return self._problem

    @property
    def unstored(self) -> int:
        """Records waiting for the store to take them."""
        return len(self._unstored)

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until every queued record is stored; False after `timeout_s`."""
        with self._written:
            return self._written.wait_for(lambda: self._pending == 0, timeout_s)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._queue.put(None)
        self._thread.join(timeout=5.0)
        if self._unstored:
            log.error("audit trail closed with %d records not stored", len(self._unstored))
        with self._lock:
            self._db.close()

    def _write(self) -> None:
        while True:
            try:
                first = self._queue.get(timeout=RETRY_S if self._unstored else None)
            except queue.Empty:
                first = None if self._closed else _RETRY
            if first is None:
                if self._unstored:
                    self._store_waiting()
                return
            if first is not _RETRY:
                self._unstored.append(first)
            while len(self._unstored) < BATCH:
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    break
                if item is None:
                    self._queue.put(None)
                    break
                self._unstored.append(item)
            self._store_waiting()

    def _store_waiting(self) -> None:
        batch = self._unstored[:BATCH]
        try:
            seqs = self._store([item.fields for item in batch])
        except Exception as error:
            why = _describe(error)
            if why != self._problem:
                log.error("audit records cannot be stored (%s): %d waiting", why, len(batch))
            self._problem = why
            # A synchronous record that was not stored never happened: its command is
            # refused. The queued ones wait for the store (in order).
            for item in batch:
                if item.event is not None:
                    item.error = why
                    self._unstored.remove(item)
                    item.event.set()
                    self._done(1)
            return
        if self._problem is not None:
            log.warning("audit records stored again (%d waited)", len(batch))
        self._problem = None
        del self._unstored[: len(batch)]
        for item, seq in zip(batch, seqs, strict=True):
            item.seq = seq
            if item.event is not None:
                item.event.set()
        self._done(len(batch))

    def _done(self, n: int) -> None:
        with self._written:
            self._pending -= n
            self._written.notify_all()

    def _store(self, batch: list[dict[str, Any]]) -> list[int]:
        """Chain and write a batch in one transaction, the head file after it, all under
        the trail's file lock (`emma users` and a running station may both append). The
        chain's end must be the head's: else the trail was changed from outside, and
        nothing is written."""
        with self._lock, _file_lock(self._lock_path):
            self._db.execute("BEGIN IMMEDIATE")
            try:
                end = _chain_end(self._db)
                self._check_head(end)
                seq, head = end
                rows, seqs = [], []
                for fields in batch:
                    seq += 1
                    fields = {"seq": seq, **{k: _text(v) for k, v in fields.items()}}
                    digest = chain_hash(head, fields)
                    rows.append((*(_column(fields[k]) for k in _FIELDS), head, digest))
                    seqs.append(seq)
                    head = digest
                self._db.executemany(
                    f"INSERT INTO audit ({', '.join(_FIELDS)}, prev, hash) "
                    f"VALUES ({', '.join('?' * (len(_FIELDS) + 2))})",
                    rows,
                )
                self._db.execute("COMMIT")
            except BaseException:
                with contextlib.suppress(sqlite3.Error):
                    self._db.execute("ROLLBACK")
                raise
            # Stored: the head follows. Should it fail (a full disk), it is written before
            # the next batch, which this process knows it stored.
            self._head_due = (seq, head)
            _write_head(self.head_path, seq, head)
            self._head_due = None
        return seqs

    def _check_head(self, end: tuple[int, str]) -> None:
        head = read_head(self.head_path)
        if self._head_due is not None and end == self._head_due:
            _write_head(self.head_path, *end)  # the head this process owed after its commit
            head = end
            self._head_due = None
        if head == end or (head is None and end == (0, GENESIS)):
            return
        if head is not None and head[0] < end[0] and _hash_at(self._db, head[0]) == head[1]:
            # The head is behind, on the chain: a writer stopped between storing its records
            # and moving the head. Nothing was removed; the head moves on to the end.
            log.warning("audit head behind the trail (%d < %d): moved to its end", head[0], end[0])
            _write_head(self.head_path, *end)
            return
        if head is None:
            raise TrailChangedError(
                f"the trail holds {end[0]} records but its head file {self.head_path} is missing"
            )
        raise TrailChangedError(
            f"the trail ends at record {end[0]} but its head says {head[0]}: the trail was "
            "changed outside the station"
        )

    def acknowledge(self, found: str, actor: Identity) -> None:
        """An admin accepts the trail as found (`found`: what was wrong): the head is set
        to its end, and that is the next record."""
        with self._lock, _file_lock(self._lock_path):
            seq, digest = _chain_end(self._db)
            previous = read_head(self.head_path)
            _write_head(self.head_path, seq, digest)
        params = {
            "found": found,
            "records": seq,
            "head_was": None if previous is None else previous[0],
        }
        self.append("audit-acknowledged", actor, "cli", params)

    # ------------------------------------------------------------------ reading

    def query(
        self,
        *,
        since: str | None = None,
        until: str | None = None,
        user: str | None = None,
        kind: str | None = None,
        limit: int = 1000,
        newest_first: bool = True,
        requests: bool = False,
    ) -> list[AuditRecord]:
        """Records by time (ISO 8601 UTC bounds, inclusive), user and kind. A command is
        its outcome; with `requests`, also the request written ahead of it (without, a
        request shows only when no outcome followed: the station stopped meanwhile)."""
        clauses, values = [] if requests else [_ANSWERED], []
        for column, op, value in (("at", ">=", since), ("at", "<=", until)):
            if value is not None:
                clauses.append(f"{column} {op} ?")
                values.append(value)
        for column, value in (("user", user), ("kind", kind)):
            if value is not None:
                clauses.append(f"{column} = ?")
                values.append(value)
        where = f"WHERE {' AND '.join(clauses)}" if clauses else ""
        order = "DESC" if newest_first else "ASC"
        with self._lock:
            rows = self._db.execute(
                f"SELECT {', '.join(_FIELDS)}, prev, hash FROM audit {where} "
                f"ORDER BY seq {order} LIMIT ?",
                (*values, int(limit)),
            ).fetchall()
        return [_record(row) for row in rows]

    def verify(self) -> Verification:
        """Walk the whole chain: every hash, every link, the sequence, and the head file."""
        with self._lock, _file_lock(self._lock_path):
            rows = self._db.execute(
                f"SELECT {', '.join(_FIELDS)}, prev, hash FROM audit ORDER BY seq"
            ).fetchall()
            head = read_head(self.head_path)
        return verify_rows(rows, head)


class AuditReader:
    """The trail's records as they are stored, read only (the flight recorder's view of it:
    it never writes, and in WAL mode it never holds the writer up)."""

    def __init__(self, data: Path) -> None:
        self.path = Path(data) / "station.sqlite3"
        self._db: sqlite3.Connection | None = None

    def after(self, seq: int, limit: int = BATCH) -> list[AuditRecord]:
        """The records stored after sequence number `seq`, oldest first, `limit` at most;
        none while there is no store yet."""
        if self._db is None:
            if not self.path.exists():
                return []
            self._db = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True)
            self._db.execute("PRAGMA busy_timeout=1000")
        rows = self._db.execute(
            f"SELECT {', '.join(_FIELDS)}, prev, hash FROM audit WHERE seq > ? "
            "ORDER BY seq LIMIT ?",
            (int(seq), int(limit)),
        ).fetchall()
        return [_record(row) for row in rows]

    def last_seq(self) -> int:
        """The last record's sequence number (0: none yet)."""
        if not self.path.exists():
            return 0
        self.after(0, 0)  # opens the store
        assert self._db is not None
        row = self._db.execute("SELECT MAX(seq) FROM audit").fetchone()
        return int(row[0] or 0)

    def close(self) -> None:
        if self._db is not None:
            self._db.close()
            self._db = None


def check_trail(data: Path) -> str | None:
    """What is wrong with the trail in `data` for a station to start on it, or None.

    An empty or missing store in a folder that held one (its head names records, or its
    session key exists) is wrong, and so is anything `verify` finds."""
    data = Path(data)
    store = data / "station.sqlite3"
    head = read_head(data / "audit.head")
    held = (head is not None and head[0] > 0) or (data / "session.key").exists()
    missing = not store.exists()
    if held and (missing or store.stat().st_size == 0):
        names = f"its head names record {head[0]}" if head else "its session key exists"
        return (
            f"the station store {store} is {'missing' if missing else 'empty'}, but this "
            f"folder held one ({names}): users, tokens and the audit trail are gone"
        )
    if missing:
        return None
    trail = AuditTrail(data)
    try:
        # A damaged page anywhere (users, tokens, sessions too), not only in the trail.
        checked = trail._db.execute("PRAGMA quick_check").fetchone()
        if checked is None or checked[0] != "ok":
            raise sqlite3.DatabaseError(f"quick_check: {checked[0] if checked else 'no answer'}")
        result = trail.verify()
    except sqlite3.DatabaseError as error:
        raise DamagedStoreError(
            f"the station store {store} (users, tokens, the audit trail) is damaged "
            f"({error}): restore the data folder from a backup; --accept-audit-damage "
            "moves the damaged store aside (kept) and begins a new one, recorded"
        ) from None
    finally:
        trail.close()
    return None if result.ok else str(result.problem)


def verify_rows(rows: list[tuple[Any, ...]], head: tuple[int, str] | None) -> Verification:
    """`AuditTrail.verify` on rows (seq, ..., prev, hash) in order, against the head file."""
    prev, expected_seq = GENESIS, 1
    for row in rows:
        record = _record(row)
        if record.seq != expected_seq:
            return Verification(
                False,
                len(rows),
                f"record {expected_seq} is missing (the next is {record.seq})",
                expected_seq,
            )
        if record.prev != prev:
            return Verification(
                False, len(rows), f"record {record.seq} does not follow its predecessor", record.seq
            )
        fields = {k: row[i] for i, k in enumerate(_FIELDS)}
        fields["params"] = json.loads(fields["params"])
        if chain_hash(prev, fields) != record.hash:
            return Verification(
                False,
                len(rows),
                f"record {record.seq} was changed after it was written",
                record.seq,
            )
        prev, expected_seq = record.hash, record.seq + 1
    if head is not None:
        seq, digest = head
        behind = 0 < seq < expected_seq - 1 and rows[seq - 1][-1] == digest
        if (seq != expected_seq - 1 or digest != prev) and not behind:
            return Verification(
                False,
                len(rows),
                f"the trail ends at record {expected_seq - 1} but its head says {seq}: "
                "records were removed from its end (or the head file was changed)",
                expected_seq,
            )
    elif rows:
        return Verification(False, len(rows), "the head file is missing", None)
    return Verification(True, len(rows))


def to_csv(records: list[AuditRecord]) -> str:
    """Records as CSV (params as JSON), in the order given."""
    out = io.StringIO()
    writer = csv.writer(out)
    names = list(AuditRecord.__dataclass_fields__)
    writer.writerow(names)
    for record in records:
        values = asdict(record)
        values["params"] = json.dumps(record.params, sort_keys=True)
        writer.writerow([values[name] for name in names])
    return out.getvalue()


def read_head(path: Path) -> tuple[int, str] | None:
    try:
        seq, digest = path.read_text().split()
        return int(seq), digest
    except (OSError, ValueError):
        return None


def _write_head(path: Path, seq: int, digest: str) -> None:
    temporary = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    with open(temporary, "w") as file:
        file.write(f"{seq} {digest}\n")
        file.flush()
        os.fsync(file.fileno())
    os.replace(temporary, path)


def _hash_at(db: sqlite3.Connection, seq: int) -> str | None:
    row = db.execute("SELECT hash FROM audit WHERE seq=?", (seq,)).fetchone()
    return None if row is None else str(row[0])


def _chain_end(db: sqlite3.Connection) -> tuple[int, str]:
    row = db.execute("SELECT seq, hash FROM audit ORDER BY seq DESC LIMIT 1").fetchone()
    return (0, GENESIS) if row is None else (int(row[0]), str(row[1]))


@contextlib.contextmanager
def _file_lock(path: Path) -> Iterator[None]:
    """The trail's lock across processes (the station, `emma users`, `emma audit`)."""
    descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)
        yield
    finally:
        os.close(descriptor)


class TrailChangedError(Exception):
    """The chain's end is not its head's: the trail was changed outside the station."""


def _describe(error: BaseException) -> str:
    if isinstance(error, TrailChangedError):
        return str(error)
    if isinstance(error, sqlite3.OperationalError | OSError) and (
        "full" in str(error).lower() or getattr(error, "errno", None) == errno.ENOSPC
    ):
        return f"the disk is full ({error})"
    return f"{type(error).__name__}: {error}"


_RETRY = _Pending({}, False)
"""The writer's own wake-up: try the waiting records again."""


def _text(value: Any) -> Any:
    """Strings as SQLite can store them: a lone surrogate (from a client's bad text) is
    written as its escape, never refused."""
    if isinstance(value, str):
        return value.encode("utf-8", "backslashreplace").decode("utf-8")
    return value


def _column(value: Any) -> Any:
    return (
        json.dumps(value, sort_keys=True, separators=(",", ":"))
        if isinstance(value, dict)
        else value
    )


def _record(row: tuple[Any, ...]) -> AuditRecord:
    values = dict(zip((*_FIELDS, "prev", "hash"), row, strict=True))
    values["params"] = json.loads(values["params"])
    return AuditRecord(**values)
