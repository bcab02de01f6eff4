"""The audit trail: every command, its outcome, every sign-in, one record each, chained.

Each record holds its time (UTC), the user and role, the client (a browser id, a token
id), the source (ui, rest, cli), the kind (`mode`, `target`, `estop`, `sign-in`, ...), the
command's parameters, and whether it was accepted or refused with the reason. Records are
append-only and chained: each stores the SHA-256 of the previous record's hash and its
own canonical JSON, and the chain's head (last sequence number and hash) is also written
to `<data>/audit.head`, so `verify` finds an edited record, a deleted one, and a deleted
tail.

Recording never delays a command: `record` puts the record on a queue (microseconds) and
a writer thread hashes and stores it, a batch per transaction. The e-stop is recorded
after it was sent, never before.

    trail = AuditTrail(data)                     # <data>/station.sqlite3, audit.head
    trail.record("mode", actor, "rest", {"mode": "teleop"}, outcome="accepted")
    trail.flush(); trail.verify()                # Verification(ok=True, records=1, ...)
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import os
import queue
import sqlite3
import threading
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal

from app.access.roles import Identity

log = logging.getLogger(__name__)

Source = Literal["ui", "rest", "cli", "station"]
Outcome = Literal["accepted", "refused"]
GENESIS = "0" * 64
"""The "previous hash" of the first record."""
BATCH = 256
"""Records written per transaction at most."""

_SCHEMA = """CREATE TABLE IF NOT EXISTS audit (
    seq INTEGER PRIMARY KEY, at TEXT NOT NULL, user TEXT, role TEXT, client TEXT,
    source TEXT NOT NULL, kind TEXT NOT NULL, params TEXT NOT NULL, outcome TEXT NOT NULL,
    reason TEXT, prev TEXT NOT NULL, hash TEXT NOT NULL)"""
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


class AuditTrail:
    """The station's audit trail: `record` from any thread, a writer thread stores."""

    def __init__(self, data: Path) -> None:
        data = Path(data)
        data.mkdir(parents=True, exist_ok=True)
        self.path = data / "station.sqlite3"
        self.head_path = data / "audit.head"
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA busy_timeout=5000")
        self._db.execute(_SCHEMA)
        self._lock = threading.Lock()
        self._queue: queue.SimpleQueue[dict[str, Any] | None] = queue.SimpleQueue()
        self._written = threading.Condition()
        self._pending = 0
        row = self._db.execute("SELECT seq, hash FROM audit ORDER BY seq DESC LIMIT 1").fetchone()
        self._seq, self._head = (0, GENESIS) if row is None else (int(row[0]), str(row[1]))
        self._closed = False
        self._thread = threading.Thread(target=self._write, name="emma-audit", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ recording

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
        """Queue one record (never blocks: the writer thread stores it)."""
        if self._closed:
            log.warning("audit trail closed: %s by %s not recorded", kind, actor.describe())
            return
        with self._written:
            self._pending += 1
        self._queue.put(
            {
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
        )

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
        with self._lock:
            self._db.close()

    def _write(self) -> None:
        while True:
            first = self._queue.get()
            if first is None:
                return
            batch = [first]
            while len(batch) < BATCH:
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    break
                if item is None:
                    self._queue.put(None)
                    break
                batch.append(item)
            try:
                self._store(batch)
            except Exception:
                log.exception("audit records could not be stored (%d lost)", len(batch))
            with self._written:
                self._pending -= len(batch)
                self._written.notify_all()

    def _store(self, batch: list[dict[str, Any]]) -> None:
        """Chain and write a batch in one transaction. The chain's end is read inside it
        (BEGIN IMMEDIATE takes the write lock): `emma users` and a running station may
        append to the same trail."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                row = self._db.execute(
                    "SELECT seq, hash FROM audit ORDER BY seq DESC LIMIT 1"
                ).fetchone()
                seq, head = (0, GENESIS) if row is None else (int(row[0]), str(row[1]))
                rows = []
                for fields in batch:
                    seq += 1
                    fields = {"seq": seq, **{k: _text(v) for k, v in fields.items()}}
                    digest = chain_hash(head, fields)
                    rows.append((*(_column(fields[k]) for k in _FIELDS), head, digest))
                    head = digest
                self._db.executemany(
                    f"INSERT INTO audit ({', '.join(_FIELDS)}, prev, hash) "
                    f"VALUES ({', '.join('?' * (len(_FIELDS) + 2))})",
                    rows,
                )
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            _write_head(self.head_path, seq, head)
        self._seq, self._head = seq, head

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
    ) -> list[AuditRecord]:
        """Records by time (ISO 8601 UTC bounds, inclusive), user and kind."""
        clauses, values = [], []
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
        with self._lock:
            rows = self._db.execute(
                f"SELECT {', '.join(_FIELDS)}, prev, hash FROM audit ORDER BY seq"
            ).fetchall()
        return verify_rows(rows, read_head(self.head_path))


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
        if seq != expected_seq - 1 or digest != prev:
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
    temporary = path.with_suffix(".tmp")
    temporary.write_text(f"{seq} {digest}\n")
    os.replace(temporary, path)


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
