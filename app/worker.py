"""What runs inside a training worker process: build the grid, train, write the table.

This module is the target of `multiprocessing` (spawn), so it imports only `emma` and the
standard library: a worker never loads the web stack. Messages go back to the station
through `events` as `(kind, payload)` pairs:

- `("progress", {...})` at least once per trainer pass;
- `("succeeded", {"table": name, "path": str, "summary": {...}})`;
- `("cancelled", {"message": str})`;
- `("failed", {"message": str})`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from emma.arm.model import Model
    from emma.tables.grid import Grid
    from emma.training.backends import Backend


WORKER_NICENESS = 19
"""How much lower than the station a worker process is scheduled (POSIX nice increment):
the most, so that on a busy machine the controller thread and the API get the CPU first
(a nice-19 process weighs about 1.5 % of a nice-0 one on a shared core)."""


class _Queue(Protocol):
    def put(self, item: Any) -> None: ...


class _Event(Protocol):
    def is_set(self) -> bool: ...


def grid_from_spec(model: Model, spec: dict[str, Any]) -> Grid:
    """The training grid that a job's grid spec describes (feet).

    spec: {"kind": "plane", "x_range_ft": [a, b], "z_range_ft": [a, b], "spacing_ft": s}
    or {"kind": "dome", "spacing_ft": s}. Raises `emma.ConfigurationError` when inconsistent.
    """
    from emma.tables import grid as grids

    kind = spec["kind"]
    spacing = float(spec["spacing_ft"])
    if kind == "plane":
        return grids.plane_grid(
            spec["x_range_ft"], spec["z_range_ft"], spacing, model=model, name="plane"
        )
    if kind == "dome":
        return grids.default_dome_grid(model, spacing)
    if kind == "volume":
        return grids.annulus_grid(
            spec["r_range_ft"], spec["z_range_ft"], spacing, model=model, name="volume"
        )
    from emma.errors import ConfigurationError

    raise ConfigurationError(f"grid kind must be 'plane', 'dome' or 'volume'; got {kind!r}")


def backend_from_spec(spec: dict[str, Any]) -> Backend:
    """The tile backend a job spec asks for ({"kind": "inline" | "local" | "ray",
    "workers": n or None (every core), "address": the Ray cluster or None}); raises
    `emma.ConfigurationError` naming what is wrong (Ray asked for but not installed, too)."""
    from emma.errors import ConfigurationError
    from emma.training.backends import make_backend

    options = spec.get("backend") or {}
    if not isinstance(options, dict):
        raise ConfigurationError("backend must be an object {kind, workers, address}")
    unknown = set(options) - {"kind", "workers", "address"}
    if unknown:
        raise ConfigurationError(
            f"unknown backend fields {sorted(unknown)}; allowed: kind, workers, address"
        )
    kind = options.get("kind", "local")
    if kind == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ConfigurationError(
                "the ray backend needs Ray on the station: pip install 'emma-station[ray]'"
            )
    return make_backend(kind, workers=options.get("workers"), address=options.get("address"))


def planned_node_count(spec: dict[str, Any]) -> int:
    """Nodes a grid spec asks for, computed before any array is allocated."""
    from emma.tables import grid as grids

    spacing = float(spec["spacing_ft"])
    if spec["kind"] == "volume":
        return int(grids.annulus_grid(spec["r_range_ft"], spec["z_range_ft"], spacing).n_inside)
    if spec["kind"] == "dome":
        ranges = (grids.DEFAULT_DOME_X_FT, grids.DEFAULT_DOME_Z_FT)
    else:
        ranges = (tuple(spec["x_range_ft"]), tuple(spec["z_range_ft"]))
    count = 1
    for start, stop in ranges:
        count *= math.floor((float(stop) - float(start)) / spacing + 1e-9) + 1
    return count


def plain(value: Any) -> Any:
    """A trainer object (dataclass, NamedTuple, numpy value) as JSON-ready data."""
    import numpy as np

    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if hasattr(value, "_asdict"):
        return plain(value._asdict())
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist()) if value.size <= 64 else None
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def run_training_job(
    model: Model,
    spec: dict[str, Any],
    table_path: str,
    events: _Queue,
    cancel: _Event,
    parent_pid: int,
    old: tuple[Model, str] | None = None,
) -> None:
    """Train the table a job spec describes and write it atomically to `table_path`.

    old: (the model of an earlier world, the file of a volume table trained in it): retrain
    that table incrementally for `model` (`emma.training.trainer.retrain_for_world`) instead.
    Never raises: every outcome is sent on `events`. The job also counts as cancelled when
    the station process (`parent_pid`) has gone, so an orphan never writes a table.
    """
    # Training may take every cycle it gets; the controller and the API come first.
    with contextlib.suppress(OSError):
        os.nice(WORKER_NICENESS)
    from emma.errors import CancelledError, EmmaError

    def cancelled() -> bool:
        return cancel.is_set() or os.getppid() != parent_pid

    try:
        from emma.tables.table import load_table, save_table
        from emma.training.tiles import DEFAULT_TILE_NODES, train_tiled
        from emma.training.trainer import TrainerSettings, retrain_for_world

        settings = TrainerSettings.from_dict(spec.get("settings") or {})
        last_sent = 0.0

        def progress(update: Any) -> None:
            nonlocal last_sent
            now = time.monotonic()
            # At most ~20 messages a second: the station stores and broadcasts each one;
            # but the last step of a tiled run always (its progress says "all done").
            last = bool(update.tiles_total) and update.tiles_done == update.tiles_total
            if now - last_sent >= 0.05 or last:
                last_sent = now
                events.put(("progress", plain(update)))

        options: dict[str, Any] = {
            "profile": spec.get("profile", "default"),
            "settings": settings,
            "seed": int(spec.get("seed", 0)),
            "progress": progress,
            "cancel": cancelled,
        }
        summary: dict[str, Any] = {}
        if old is None:
            table = train_tiled(
                model,
                grid_from_spec(model, spec["grid"]),
                backend=backend_from_spec(spec),
                tile_nodes=int(spec.get("tile_nodes", DEFAULT_TILE_NODES)),
                **options,
            )
        else:
            old_model, old_path = old
            old_table = load_table(old_path, old_model)
            table, report = retrain_for_world(old_model, model, old_table, **options)
            summary = {"retrain": plain(report)}
        if cancelled():
            raise CancelledError("cancelled before the table was written")
        path = Path(table_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        save_table(table, path)
        events.put(("succeeded", {"path": str(path), **summary}))
    except CancelledError as error:
        events.put(("cancelled", {"message": str(error) or "cancelled"}))
    except (EmmaError, ValueError, KeyError, TypeError) as error:
        events.put(("failed", {"message": f"{type(error).__name__}: {error}"}))
    except BaseException as error:  # the worker must always report, whatever went wrong
        events.put(
            (
                "failed",
                {
                    "message": f"{type(error).__name__}: {error}",
                    "traceback": traceback.format_exc(limit=8),
                },
            )
        )
