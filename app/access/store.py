"""Users, bearer tokens and sessions, in the station's SQLite (`<data>/station.sqlite3`).

Passwords are hashed with argon2id (argon2-cffi: memory-hard, the OWASP choice; a
verification takes about 50 ms, so the API runs it in a worker thread). Bearer tokens and
session ids are 256-bit random strings; only their SHA-256 is stored (a high-entropy
secret needs no slow hash), so a copy of the database signs nobody in. A token is shown
once, when it is made.

    store = AccessStore(data / "station.sqlite3")
    store.add_user("ana", "operator", "correct horse battery")
    token = store.create_token("ana", label="plant-scada")      # "emma_..." shown once
    store.identify_token(token)                                 # User("ana", "operator")
"""

from __future__ import annotations

import contextlib
import hashlib
import re
import secrets
import sqlite3
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from app.access.roles import Role, check_role
from app.errors import DamagedStoreError, DiskFullError, UserError

USER_NAME_PATTERN = r"^[a-z][a-z0-9_.-]{0,31}$"
_USER_NAME = re.compile(USER_NAME_PATTERN)
MIN_PASSWORD_LENGTH = 10
TOKEN_PREFIX = "emma_"
USE_RESOLUTION_S = 60.0
"""A token's "last used" time is kept to the minute."""
SESSION_TTL_S = 12 * 3600.0
"""A session lasts a shift: 12 hours from sign-in."""

_SCHEMA = (
    """CREATE TABLE IF NOT EXISTS users (
        name TEXT PRIMARY KEY, role TEXT NOT NULL, password_hash TEXT,
        created_at REAL NOT NULL)""",
    """CREATE TABLE IF NOT EXISTS tokens (
        id TEXT PRIMARY KEY, user TEXT NOT NULL, token_hash TEXT NOT NULL UNIQUE,
        label TEXT NOT NULL, created_at REAL NOT NULL, last_used_at REAL)""",
    """CREATE TABLE IF NOT EXISTS sessions (
        id_hash TEXT PRIMARY KEY, user TEXT NOT NULL, created_at REAL NOT NULL,
        expires_at REAL NOT NULL)""",
)


class Hasher(Protocol):
    """How passwords are hashed and checked (argon2id): in this thread (`LocalHasher`) or
    in the station's sign-in worker (`app.station.PooledHasher`)."""

    def hash(self, password: str) -> str: ...

    def verify(self, password_hash: str, password: str) -> tuple[bool, bool]:
        """(whether `password` matches, whether the hash should be made again)."""
        ...


class LocalHasher:
    """argon2id in the caller's thread (the command line, tests)."""

    def hash(self, password: str) -> str:
        from app.access.passwords import argon2_hash

        return argon2_hash(password)

    def verify(self, password_hash: str, password: str) -> tuple[bool, bool]:
        from app.access.passwords import argon2_verify

        return argon2_verify(password_hash, password)


@dataclass(frozen=True)
class User:
    """A user of the station: name and role."""

    name: str
    role: Role


@dataclass(frozen=True)
class TokenInfo:
    """A bearer token as listed (never the token itself)."""

    id: str
    user: str
    label: str
    created_at: float
    last_used_at: float | None


def check_user_name(name: str) -> str:
    """`name` if it is a plain user name, else `UserError` saying what is allowed."""
    if not isinstance(name, str) or not _USER_NAME.fullmatch(name):
        raise UserError(
            f"user name {name!r} is not allowed: 1 to 32 of lower-case letters, digits, "
            "'_', '.' or '-', starting with a letter"
        )
    return name


def check_password(password: str) -> str:
    if not isinstance(password, str) or len(password) < MIN_PASSWORD_LENGTH:
        raise UserError(f"a password must have at least {MIN_PASSWORD_LENGTH} characters")
    return password


def _digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


class AccessStore:
    """Users, tokens and sessions in one SQLite file; safe to use from several threads
    and from several processes (WAL): `emma users` changes what a running station sees."""

    def __init__(self, path: Path, *, hasher: Hasher | None = None) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._lock = threading.Lock()
        self._used: dict[str, float] = {}
        try:
            self._db = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.execute("PRAGMA busy_timeout=5000")
            for statement in _SCHEMA:
                self._db.execute(statement)
        except sqlite3.DatabaseError as error:
            raise DamagedStoreError(
                f"the station store {path} (users, tokens, the audit trail) is damaged "
                f"({error}); it is not reset from here: restore it from a backup, or move it "
                "aside by hand to start with no users and a new audit trail"
            ) from None
        self._hasher: Hasher = hasher if hasher is not None else LocalHasher()

    def close(self) -> None:
        with self._lock:
            self._db.close()

    # ------------------------------------------------------------------ users

    def add_user(self, name: str, role: str, password: str | None) -> User:
        """A new user (`UserError` if the name is taken or anything is not allowed).
        password None: the user signs in with tokens only."""
        user = User(check_user_name(name), check_role(role))
        hashed = None if password is None else self._hasher.hash(check_password(password))
        with self._lock:
            try:
                self._db.execute(
                    "INSERT INTO users (name, role, password_hash, created_at) VALUES (?,?,?,?)",
                    (user.name, user.role, hashed, time.time()),
                )
            except sqlite3.IntegrityError:
                raise UserError(f"user {name!r} exists already") from None
        return user

    def users(self) -> list[User]:
        with self._lock:
            rows = self._db.execute("SELECT name, role FROM users ORDER BY name").fetchall()
        return [User(name, role) for name, role in rows]

    def user(self, name: str) -> User | None:
        with self._lock:
            row = self._db.execute("SELECT name, role FROM users WHERE name=?", (name,)).fetchone()
        return None if row is None else User(row[0], row[1])

    def set_password(self, name: str, password: str) -> None:
        hashed = self._hasher.hash(check_password(password))
        self._change("UPDATE users SET password_hash=? WHERE name=?", (hashed, name), name)
        self.end_sessions(name)

    def set_role(self, name: str, role: str) -> None:
        self._change("UPDATE users SET role=? WHERE name=?", (check_role(role), name), name)

    def remove_user(self, name: str) -> None:
        """Remove a user, their tokens and their sessions."""
        self._change("DELETE FROM users WHERE name=?", (name,), name)
        with self._lock:
            self._db.execute("DELETE FROM tokens WHERE user=?", (name,))
            self._db.execute("DELETE FROM sessions WHERE user=?", (name,))

    def _change(self, statement: str, values: tuple[object, ...], name: str) -> None:
        with self._lock:
            changed = self._db.execute(statement, values).rowcount
        if not changed:
            raise UserError(f"no user {name!r}")

    def verify_password(self, name: str, password: str) -> User | None:
        """The user if `password` is theirs, else None (slow on purpose: argon2)."""
        if not _USER_NAME.fullmatch(name or ""):
            self._hasher.hash(password or "x")  # the same work: timing tells nothing
            return None
        with self._lock:
            row = self._db.execute(
                "SELECT name, role, password_hash FROM users WHERE name=?", (name,)
            ).fetchone()
        if row is None or row[2] is None:
            # The same work as a real check, so that timing does not tell names apart.
            self._hasher.hash(password or "x")
            return None
        ok, rehash = self._hasher.verify(row[2], password)
        if not ok:
            return None
        if rehash:
            with self._lock:
                self._db.execute(
                    "UPDATE users SET password_hash=? WHERE name=?",
                    (self._hasher.hash(password), name),
                )
        return User(row[0], row[1])

    # ------------------------------------------------------------------ tokens

    def create_token(self, name: str, *, label: str = "") -> str:
        """A new bearer token for user `name`: returned once, stored as its hash."""
        if self.user(name) is None:
            raise UserError(f"no user {name!r}")
        token = TOKEN_PREFIX + secrets.token_urlsafe(32)
        token_id = secrets.token_hex(4)
        with self._lock:
            self._db.execute(
                "INSERT INTO tokens (id, user, token_hash, label, created_at) VALUES (?,?,?,?,?)",
                (token_id, name, _digest(token), label[:100], time.time()),
            )
        return token

    def identify_token(self, token: str) -> tuple[User, str] | None:
        """The user of a bearer token and the token's id, or None."""
        if not token.startswith(TOKEN_PREFIX):
            return None
        now = time.time()
        with self._lock:
            row = self._db.execute(
                "SELECT t.id, u.name, u.role FROM tokens t JOIN users u ON u.name = t.user "
                "WHERE t.token_hash=?",
                (_digest(token),),
            ).fetchone()
            # "last used" to the minute: a write per request would cost every request. A
            # full disk keeps it unwritten, never the request from being answered.
            if row is not None and now - self._used.get(row[0], 0.0) > USE_RESOLUTION_S:
                self._used[row[0]] = now
                with contextlib.suppress(sqlite3.OperationalError):
                    self._db.execute("UPDATE tokens SET last_used_at=? WHERE id=?", (now, row[0]))
        return None if row is None else (User(row[1], row[2]), str(row[0]))

    def user_of_token_id(self, token_id: str) -> User | None:
        """The user of the token with id `token_id` while it exists, else None."""
        with self._lock:
            row = self._db.execute(
                "SELECT u.name, u.role FROM tokens t JOIN users u ON u.name = t.user WHERE t.id=?",
                (token_id,),
            ).fetchone()
        return None if row is None else User(row[0], row[1])

    def tokens(self, name: str | None = None) -> list[TokenInfo]:
        query = "SELECT id, user, label, created_at, last_used_at FROM tokens"
        with self._lock:
            if name is None:
                rows = self._db.execute(query + " ORDER BY created_at").fetchall()
            else:
                rows = self._db.execute(
                    query + " WHERE user=? ORDER BY created_at", (name,)
                ).fetchall()
        return [TokenInfo(*row) for row in rows]

    def revoke_token(self, token_id: str) -> None:
        with self._lock:
            changed = self._db.execute("DELETE FROM tokens WHERE id=?", (token_id,)).rowcount
        if not changed:
            raise UserError(f"no token {token_id!r}")

    # ------------------------------------------------------------------ sessions

    def create_session(self, name: str, *, ttl_s: float = SESSION_TTL_S) -> str:
        """A new session for user `name`; returns its id (the cookie carries it signed)."""
        session = secrets.token_urlsafe(32)
        now = time.time()
        with self._lock:
            try:
                self._db.execute("DELETE FROM sessions WHERE expires_at < ?", (now,))
                self._db.execute(
                    "INSERT INTO sessions (id_hash, user, created_at, expires_at) VALUES (?,?,?,?)",
                    (_digest(session), name, now, now + ttl_s),
                )
            except sqlite3.OperationalError as error:
                raise DiskFullError(
                    f"no session could be stored: the disk is full ({error})"
                ) from None
        return session

    def identify_session(self, session: str) -> User | None:
        """The user of a live session, or None (unknown, ended or expired)."""
        with self._lock:
            row = self._db.execute(
                "SELECT u.name, u.role FROM sessions s JOIN users u ON u.name = s.user "
                "WHERE s.id_hash=? AND s.expires_at >= ?",
                (_digest(session), time.time()),
            ).fetchone()
        return None if row is None else User(row[0], row[1])

    def end_session(self, session: str) -> None:
        with self._lock:
            self._db.execute("DELETE FROM sessions WHERE id_hash=?", (_digest(session),))

    def end_sessions(self, name: str) -> None:
        with self._lock:
            self._db.execute("DELETE FROM sessions WHERE user=?", (name,))
