"""The station's data folder: private to the station's user, and damaged stores kept.

secure_data_folder(data)     # 0700, its private files 0600, umask 077 from now on
move_aside(data / "jobs.sqlite3")    # -> jobs.sqlite3.damaged-20261224-134512 (+ WAL)
"""

from __future__ import annotations

import os
import time
from pathlib import Path

PRIVATE_FILES = (
    "station.sqlite3",
    "station.sqlite3-wal",
    "station.sqlite3-shm",
    "jobs.sqlite3",
    "jobs.sqlite3-wal",
    "jobs.sqlite3-shm",
    "session.key",
    "audit.head",
    "audit.lock",
)
"""Files of a data folder that hold secrets or the record (the argon2 hashes among them)."""


def secure_data_folder(data: Path) -> Path:
    """Make `data` the station's own: created 0700, its private files 0600, and this
    process's new files private too (umask 077). Returns `data`."""
    os.umask(0o077)
    data = Path(data)
    data.mkdir(parents=True, exist_ok=True, mode=0o700)
    for path in (data, *(data / name for name in PRIVATE_FILES)):
        try:
            path.chmod(0o700 if path.is_dir() else 0o600)
        except FileNotFoundError:
            pass
        except PermissionError:
            pass  # another user's file: opening it will say so
    return data


def move_aside(path: Path) -> Path | None:
    """Move a (damaged) SQLite store and its WAL files aside, kept under a new name;
    returns the kept copy's path (None when there is none)."""
    path = Path(path)
    if not path.exists():
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    kept = path.with_name(f"{path.name}.damaged-{stamp}")
    path.rename(kept)
    for suffix in ("-wal", "-shm"):
        extra = path.with_name(path.name + suffix)
        if extra.exists():
            extra.rename(kept.with_name(kept.name + suffix))
    return kept
