"""Edge layers kept on disk between processes, keyed by the table, model, settings and code."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from emma.tables.table import Table


def edge_cache_dir() -> Path:
    """Where edge layers are kept between processes: `EMMA_CACHE_DIR`, else
    `$XDG_CACHE_HOME/emma` (`~/.cache/emma`)."""
    folder = os.environ.get("EMMA_CACHE_DIR")
    if folder:
        return Path(folder)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "emma"


_LAYER_CODE = (
    "ik/table_ik.py",
    "ik/beyond.py",
    "ik/region.py",
    "ik/numpy_path.py",
    "ik/answers.py",
    "ik/cells.py",
    "ik/_numpy.py",
    "ik/_ik_kernels.py",
    "arm/_kernels.py",
    "arm/_world_kernels.py",
    "arm/clearance.py",
    "arm/kinematics.py",
)
"""The modules (under emma/) whose code an edge layer depends on."""


@functools.cache
def _code_digest() -> str:
    """A digest of the code that builds an edge layer: another version builds it anew."""
    digest = hashlib.blake2b(digest_size=16)
    package = Path(__file__).resolve().parents[1]  # emma/
    for name in _LAYER_CODE:
        digest.update((package / name).read_bytes())
    return digest.hexdigest()


def _layer_file(key: tuple[Any, ...]) -> Path:
    name = hashlib.blake2b(repr((key, _code_digest())).encode(), digest_size=16).hexdigest()
    return edge_cache_dir() / f"edge-layer-{name}.npz"


def _cached_layer(key: tuple[Any, ...]) -> tuple[np.ndarray, np.ndarray] | None:
    """An edge layer another process built for the same table, model, settings and code
    (a layer takes seconds to build for a large table; it is a fixed function of them)."""
    path = _layer_file(key)
    try:
        with np.load(path, allow_pickle=False) as stored:
            if str(stored["key"]) != repr((key, _code_digest())):
                return None
            q10, filled = np.array(stored["q10"]), np.array(stored["filled"])
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, zlib.error):
        return None
    q10.flags.writeable = filled.flags.writeable = False
    return q10, filled


def _keep_layer(key: tuple[Any, ...], layer: tuple[np.ndarray, np.ndarray]) -> None:
    """Write an edge layer for the next process (atomically; a cache that cannot be
    written is only slower)."""
    path = _layer_file(key)
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(handle, "wb") as file:
                np.savez(file, key=repr((key, _code_digest())), q10=layer[0], filled=layer[1])
            os.replace(temporary, path)
        finally:
            with contextlib.suppress(OSError):
                os.unlink(temporary)


def _table_digest(table: Table) -> str:
    """A digest of what a table's edge layer depends on: its grid and configurations."""
    digest = hashlib.blake2b(digest_size=16)
    for array in (*table.grid.axes, table.q10, table.reached):
        digest.update(np.ascontiguousarray(array).tobytes())
    digest.update(table.grid.kind.encode())
    return digest.hexdigest()
