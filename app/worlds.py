"""The worlds a station has run: the edited world's file and every revision by its hash.

An engineer's edits (`Station.put_object`, `Station.delete_object`) are saved at once to
`<data>/worlds/<name>.toml`, so `emma serve --world <data>/worlds/<name>.toml` starts on
them again, and each revision the station ran is kept under `<data>/worlds/history/`
by its hash: incremental retraining of a table needs the world it was trained in
(`find`). Files are self-contained (a waste surface from a mesh is written as its
heights) and written atomically.
"""

from __future__ import annotations

import threading
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from emma.errors import EmmaError

if TYPE_CHECKING:
    from emma.arm.tank import Obstacle
    from emma.tables.table import Table
    from emma.world.file import World
    from emma.world.impact import TableImpact

HISTORY = "history"


def object_params(obstacle: Obstacle) -> dict[str, Any]:
    """An object's fields (but its name) as plain data: an audit record's parameters."""
    fields = asdict(obstacle)
    fields.pop("name")
    return {k: list(v) if isinstance(v, tuple) else v for k, v in fields.items()}


def table_world_hash(table: Table) -> str:
    """The hash of the world `table` was trained in (the empty tank's for older tables)."""
    from emma.tables.table import EMPTY_CONTENTS_HASH

    return str(table.meta.get("world_hash") or EMPTY_CONTENTS_HASH)


@dataclass(frozen=True)
class WorldChange:
    """What one edit did: the new world, whether the object was new, what the change does
    to the active table (None: not measured), whether that table still fits, and where the
    edited world was saved."""

    world: World
    created: bool
    impact: TableImpact | None
    table_fits: bool
    saved_to: Path


class WorldArchive:
    """The world files under `folder` (`<data>/worlds`)."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self._lock = threading.Lock()

    def _history_path(self, world: World) -> Path:
        return self.folder / HISTORY / f"{world.name}-r{world.revision}-{world.hash[:16]}.toml"

    def keep(self, world: World) -> Path:
        """Keep `world` in the history (once per revision and hash); returns its file."""
        from emma.world.file import save_world

        path = self._history_path(world)
        with self._lock:
            if not path.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                save_world(world, path, self_contained=True)
        return path

    def save_current(self, world: World) -> Path:
        """Write `world` as the edited world's file (and keep it in the history)."""
        from emma.world.file import save_world

        self.keep(world)
        path = self.folder / f"{world.name}.toml"
        with self._lock:
            save_world(world, path, self_contained=True)
        return path

    def find(self, world_hash: str) -> World | None:
        """The world of hash `world_hash` that this station ran (the empty tank too)."""
        from emma.world.file import EMPTY, load_world

        if world_hash == EMPTY.hash:
            return EMPTY
        for path in sorted((self.folder / HISTORY).glob(f"*-{world_hash[:16]}.toml")):
            try:
                world = load_world(path)
            except (EmmaError, OSError):
                continue
            if world.hash == world_hash:
                return world
        return None


__all__ = ["WorldArchive", "WorldChange", "object_params", "table_world_hash"]
