"""argon2id password hashing (argon2-cffi: memory-hard, the OWASP choice; about 50 ms a
check). Plain functions of plain values, so that the station runs them in its sign-in
worker process (`app.pool`) and the command line in its own thread."""

from __future__ import annotations


def argon2_hash(password: str) -> str:
    """The argon2id hash of `password` (argon2-cffi's defaults)."""
    from argon2 import PasswordHasher

    return str(PasswordHasher().hash(password))


def argon2_verify(password_hash: str, password: str) -> tuple[bool, bool]:
    """Whether `password` matches `password_hash`, and whether the hash needs a rehash."""
    from argon2 import PasswordHasher
    from argon2.exceptions import InvalidHashError, VerificationError

    hasher = PasswordHasher()
    try:
        hasher.verify(password_hash, password)
    except (VerificationError, InvalidHashError):
        return False, False
    return True, bool(hasher.check_needs_rehash(password_hash))


def warm_argon2() -> None:
    """Load argon2 before the first sign-in (a worker's warm-up)."""
    argon2_hash("warm-up")
