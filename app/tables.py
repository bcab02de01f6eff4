"""The table registry: the committed tables and the trained ones in the data folder.

A table is known by its name, the file stem. Names are plain words (`[A-Za-z0-9_-]`,
at most 64 characters): a name with a path, a dot or anything else is refused before any
file is touched. Committed tables (`tables/`) are read-only; trained tables go to
`<data>/tables/`. A trained table may not take a committed table's name.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from app.errors import InvalidTableNameError, TableNameTakenError, UnknownTableError

if TYPE_CHECKING:
    from emma.arm.model import Model
    from emma.ik.table_ik import TableIK
    from emma.tables.table import Table

TABLE_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"
_NAME = re.compile(TABLE_NAME_PATTERN)
TABLE_SUFFIX = ".npz"

TableSource = Literal["committed", "trained"]


def check_table_name(name: str) -> str:
    """`name` if it is a plain table name; else `InvalidTableNameError` saying what is allowed."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise InvalidTableNameError(
            f"table name {name!r} is not allowed: use 1 to 64 letters, digits, '_' or '-', "
            "starting with a letter or digit (no paths, dots or spaces)"
        )
    return name


@dataclass(frozen=True)
class TableEntry:
    """A table file the registry knows: its name, where it is, and where it came from."""

    name: str
    path: Path
    source: TableSource


@dataclass(frozen=True)
class ActiveTable:
    """The table the controller's IK uses now: its name, file, the loaded table, its IK."""

    name: str
    path: Path
    table: Table
    ik: TableIK


@dataclass(frozen=True)
class TableSummary:
    """Figures of one table for lists and the API (inches, degrees: see `Table.stats`)."""

    name: str
    source: TableSource
    grid: dict[str, Any]
    stats: dict[str, Any]
    meta: dict[str, Any]


class TableRegistry:
    """Lists, loads (cached) and plots the tables of the committed and the data folders.

    committed_dir: read-only folder of committed tables (`tables/`).
    trained_dir: folder where training jobs write (`<data>/tables/`), created on demand.
    """

    def __init__(self, model: Model, *, committed_dir: Path, trained_dir: Path) -> None:
        self.model = model
        self.committed_dir = Path(committed_dir)
        self.trained_dir = Path(trained_dir)
        self._lock = threading.Lock()
        # (path, mtime_ns, size) -> loaded table / rendered plot
        self._tables: dict[Path, tuple[tuple[int, int], Table]] = {}
        self._plots: dict[Path, tuple[tuple[int, int], bytes]] = {}
        self.render: Callable[[Path, Model, str], bytes] = _render_here
        """How a picture is made: `(file, model, title) -> PNG` (the station renders in
        its plot worker)."""

    # ------------------------------------------------------------------ listing

    def entries(self) -> list[TableEntry]:
        """Every table, committed first, each group sorted by name."""
        found: dict[str, TableEntry] = {}
        for folder, source in ((self.committed_dir, "committed"), (self.trained_dir, "trained")):
            if not folder.is_dir():
                continue
            for path in sorted(folder.glob(f"*{TABLE_SUFFIX}")):
                name = path.name[: -len(TABLE_SUFFIX)]
                if _NAME.fullmatch(name) and name not in found:
                    found[name] = TableEntry(name, path, source)  # type: ignore[arg-type]
        return list(found.values())

    def entry(self, name: str) -> TableEntry:
        """The table called `name`; `InvalidTableNameError` or `UnknownTableError`."""
        check_table_name(name)
        for entry in self.entries():
            if entry.name == name:
                return entry
        known = ", ".join(e.name for e in self.entries()) or "none"
        raise UnknownTableError(f"no table named {name!r}; known tables: {known}")

    def exists(self, name: str) -> bool:
        check_table_name(name)
        return any(entry.name == name for entry in self.entries())

    def new_table_path(self, name: str) -> Path:
        """Where a training job writes table `name`; `TableNameTakenError` if it exists."""
        check_table_name(name)
        if self.exists(name):
            raise TableNameTakenError(f"a table named {name!r} exists already; choose another name")
        return self.trained_dir / f"{name}{TABLE_SUFFIX}"

    def set_model(self, model: Model) -> None:
        """Check tables against `model` from now on (the world was edited)."""
        with self._lock:
            self.model = model
            self._tables.clear()

    # ------------------------------------------------------------------ loading

    def load(self, name: str) -> Table:
        """The table called `name`, loaded and checked against the running model (cached).

        Raises `emma.TableError` (or `ModelMismatchError`) for a file that cannot be used.
        """
        from emma.tables.table import load_table

        entry = self.entry(name)
        stamp = _stamp(entry.path)
        with self._lock:
            cached = self._tables.get(entry.path)
            if cached is not None and cached[0] == stamp:
                return cached[1]
        table = load_table(entry.path, self.model)
        with self._lock:
            self._tables[entry.path] = (stamp, table)
        return table

    def summary(self, name: str) -> TableSummary:
        """Counts and figures of table `name`."""
        entry = self.entry(name)
        table = self.load(name)
        return summarise(entry, table)

    def plot_png(self, name: str) -> bytes:
        """A PNG of the table's TCP error, neighbour penalty, reachability and a few arms
        (`emma.tables.plotting.render_png`, cached per file version)."""
        entry = self.entry(name)
        table = self.load(name)
        stamp = _stamp(entry.path)
        with self._lock:
            cached = self._plots.get(entry.path)
            if cached is not None and cached[0] == stamp:
                return cached[1]
        del table  # loaded (and checked) above; the renderer loads its own copy
        png = self.render(entry.path, self.model, f"table {name}")
        with self._lock:
            self._plots[entry.path] = (stamp, png)
        return png


def _render_here(path: Path, model: Model, title: str) -> bytes:
    from app.pool.tasks import render_table_png

    return render_table_png(path, model, title)


def _stamp(path: Path) -> tuple[int, int]:
    stat = path.stat()
    return (stat.st_mtime_ns, stat.st_size)


def summarise(entry: TableEntry, table: Table) -> TableSummary:
    """The figures of a loaded table for the API (non-finite numbers become None)."""
    return TableSummary(
        name=entry.name,
        source=entry.source,
        grid=_plain(table.grid.describe()),
        stats=_plain(table.stats()),
        meta=_plain(table.meta),
    )


def _plain(value: Any) -> Any:
    """Metadata as JSON-ready data (mappings, sequences, numbers, strings)."""
    if isinstance(value, dict) or hasattr(value, "items"):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
