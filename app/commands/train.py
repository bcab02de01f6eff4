"""`emma train`: train an IK table with a progress bar; Ctrl-C stops and writes nothing.

emma train                       # the default plane grid -> data/tables/plane.npz
emma train --grid dome           # the region under the dome -> data/tables/under-dome.npz
emma train --spacing 3 --output coarse --seed 7         # -> data/tables/coarse.npz
emma train --output tables/default.npz --force          # retrain a committed table
emma train --grid volume --spacing 1 --output tank-1ft  # the whole ring, every core
emma train --grid volume --backend ray --address ray://head:10001   # on a Ray cluster

A bare name goes to the data folder's tables (`--data`, default as `emma serve`), where a
running station lists it; a path is a path. An existing file, and any file in the
committed `tables/` folder, is overwritten only with `--force`.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import tempfile
from pathlib import Path
from types import FrameType
from typing import Any

from emma import EmmaError, default_model
from emma.arm.model import Model
from emma.errors import CancelledError
from emma.tables.grid import (
    DEFAULT_DOME_X_FT,
    DEFAULT_DOME_Z_FT,
    DEFAULT_PLANE_X_FT,
    DEFAULT_PLANE_Z_FT,
    Grid,
    annulus_grid,
    plane_grid,
)
from emma.tables.table import Table, load_table, save_table
from emma.training.backends import BACKENDS, make_backend
from emma.training.profiles import PROFILES
from emma.training.tiles import DEFAULT_TILE_NODES, train_tiled
from emma.training.trainer import SCHEDULES, TrainerSettings, TrainingProgress, retrain_for_world

DEFAULT_NAMES = {"plane": "default", "dome": "dome", "volume": "volume"}
"""The grids' names (recorded in the table)."""
DEFAULT_OUTPUTS = {"plane": "plane", "dome": "under-dome", "volume": "volume"}
"""Where a table goes without --output: names no committed table has, so that a station
on the data folder lists it (a committed table of the same name would hide it)."""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train an IK table (progress bar; Ctrl-C stops, nothing is written)",
        description=(
            "Train an IK table on a grid of the mast-angle-0 plane and write it atomically. "
            "Without options: the default plane grid (x 15..36 ft, z 1..29 ft, 1 ft), "
            "the default profile and schedule, seed 0, written to data/tables/plane.npz "
            "(an existing table, or one in the committed tables/ folder, only with --force)."
        ),
    )
    parser.add_argument(
        "--grid",
        choices=("plane", "dome", "volume"),
        default="plane",
        help=(
            "plane: the default cross-section; dome: z 30..38 ft under the dome; volume: the "
            "3-D ring the plane sweeps round the mast (r 15..36, z 1..29 ft), for a world "
            "whose contents break the tank's symmetry"
        ),
    )
    parser.add_argument(
        "--world",
        type=Path,
        default=None,
        metavar="FILE",
        help="world model file (the tank's contents) the table is trained in; default: empty",
    )
    parser.add_argument(
        "--from-table",
        type=Path,
        default=None,
        metavar="PATH",
        help=(
            "retrain incrementally: start from this 3-D table (trained in --from-world) and "
            "retrain only the nodes the change of world touches"
        ),
    )
    parser.add_argument(
        "--from-world",
        type=Path,
        default=None,
        metavar="FILE",
        help="the world --from-table was trained in (default: the empty tank)",
    )
    parser.add_argument(
        "--spacing",
        type=float,
        default=None,
        metavar="FT",
        help="node spacing (default 1 ft; 2 ft for --grid volume)",
    )
    parser.add_argument(
        "--x-range", type=float, nargs=2, metavar=("START", "STOP"), help="radial extent, ft"
    )
    parser.add_argument(
        "--z-range", type=float, nargs=2, metavar=("START", "STOP"), help="height extent, ft"
    )
    parser.add_argument("--profile", choices=sorted(PROFILES), default="default")
    parser.add_argument("--schedule", choices=SCHEDULES, default="default")
    parser.add_argument(
        "--setting",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override one trainer setting (JSON value), e.g. --setting coevolution_passes=50",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help=(
            "where the tiles train: local (a process pool over this machine's cores), ray "
            "(a Ray cluster: pip install 'emma-station[ray]'), inline (this process); the "
            "same table on every one"
        ),
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="processes or Ray CPUs (default: every core)"
    )
    parser.add_argument(
        "--address",
        default=None,
        help="ray only: 'auto', 'ray://host:port' or 'host:port' (default: a local cluster)",
    )
    parser.add_argument(
        "--tile-nodes",
        type=int,
        default=DEFAULT_TILE_NODES,
        help=f"nodes per tile (default {DEFAULT_TILE_NODES}); a grid this small is one tile",
    )
    parser.add_argument(
        "--output",
        default=None,
        metavar="NAME|PATH",
        help="a name (written to DATA/tables/NAME.npz; not a committed table's) or a path; "
        "default: plane, under-dome or volume",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--data", type=Path, default=None, help="the station's data folder")
    parser.add_argument(
        "--force", action="store_true", help="overwrite an existing or a committed table"
    )
    parser.set_defaults(handler=run)


def build_grid(args: argparse.Namespace, model: Model) -> Grid:
    """The grid the options describe."""
    if args.grid == "volume":
        return annulus_grid(
            args.x_range or DEFAULT_PLANE_X_FT,
            args.z_range or DEFAULT_PLANE_Z_FT,
            2.0 if args.spacing is None else args.spacing,
            model=model,
            name=DEFAULT_NAMES[args.grid],
        )
    x_default, z_default = (
        (DEFAULT_PLANE_X_FT, DEFAULT_PLANE_Z_FT)
        if args.grid == "plane"
        else (DEFAULT_DOME_X_FT, DEFAULT_DOME_Z_FT)
    )
    return plane_grid(
        args.x_range or x_default,
        args.z_range or z_default,
        1.0 if args.spacing is None else args.spacing,
        model=model,
        name=DEFAULT_NAMES[args.grid],
    )


def _old_table(args: argparse.Namespace) -> tuple[Model, Table] | None:
    """The table to retrain incrementally and the model it was trained for, or None."""
    from emma.world.file import load_world

    if args.from_table is None:
        if args.from_world is not None:
            raise EmmaError("--from-world goes with --from-table (the table trained in it)")
        return None
    if args.grid != "volume":
        raise EmmaError("incremental retraining (--from-table) is for --grid volume tables")
    old_model = default_model() if args.from_world is None else load_world(args.from_world).model()
    return old_model, load_table(args.from_table, old_model)


def build_settings(args: argparse.Namespace) -> TrainerSettings:
    """The schedule's settings with the --setting overrides."""
    data = TrainerSettings.preset(args.schedule).to_dict()
    for item in args.setting:
        name, sep, text = item.partition("=")
        if not sep:
            raise EmmaError(f"--setting wants NAME=VALUE; got {item!r}")
        try:
            data[name] = json.loads(text)
        except json.JSONDecodeError:
            data[name] = text
    return TrainerSettings.from_dict(data)


def output_path(args: argparse.Namespace) -> Path:
    """Where the table goes: a bare name lands in the data folder's tables; a committed
    table or an existing file is refused (`SystemExit`, exit 2) unless `--force`."""
    from app.errors import InvalidTableNameError
    from app.settings import COMMITTED_TABLES_DIR, load_settings
    from app.tables import check_table_name

    name = args.output or DEFAULT_OUTPUTS[args.grid]
    if "/" in name or name.endswith(".npz"):
        path = Path(name)
    else:
        try:
            check_table_name(name)
        except InvalidTableNameError as error:
            print(f"emma train: {error}", file=sys.stderr)
            raise SystemExit(2) from None
        shadowed = COMMITTED_TABLES_DIR / f"{name}.npz"
        if shadowed.exists():
            print(
                f"emma train: a table named {name!r} is committed ({shadowed}): one trained "
                "under that name would be hidden by it in a station's list; choose another "
                "--output (or give the committed file's path with --force to retrain it)",
                file=sys.stderr,
            )
            raise SystemExit(2)
        data = args.data if args.data is not None else load_settings().data
        path = Path(data) / "tables" / f"{name}.npz"
    committed = path.resolve().parent == COMMITTED_TABLES_DIR.resolve()
    if not args.force and (committed or path.exists()):
        what = "a committed table" if committed else "an existing table"
        print(
            f"emma train: {path} is {what}; add --force to overwrite it, or choose another "
            "--output",
            file=sys.stderr,
        )
        raise SystemExit(2)
    try:  # refused now, not after a training run of minutes or hours
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path.parent):
            pass
    except OSError as error:
        print(
            f"emma train: cannot write a table to {path}: {error.strerror or error}; "
            "choose another --output",
            file=sys.stderr,
        )
        raise SystemExit(2) from None
    return path


class _Bar:
    """A tqdm bar fed by TrainingProgress: passes, nodes reached, penalty."""

    def __init__(self, quiet: bool) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=None, unit="pass", disable=quiet, file=sys.stderr, leave=True)

    def __call__(self, update: TrainingProgress) -> None:
        self.bar.update(update.pass_number - self.bar.n)
        if update.tiles_total:
            self.bar.unit = "step"
            self.bar.total = update.tiles_total
            self.bar.set_postfix_str(
                f"tiles: {update.tiles_done}/{update.tiles_total} steps, nodes "
                f"{update.nodes_done}/{update.nodes_total} trained, {update.nodes_reached} "
                f"reached, FK {update.fk_evaluations:,}",
                refresh=False,
            )
            return
        self.bar.set_postfix_str(
            f"{update.phase} reached {update.nodes_reached}/{update.nodes_total} "
            f"penalty {update.penalty_mean_rad:.3f} rad max step {update.max_step_deg:.1f} deg "
            f"FK {update.fk_evaluations:,}",
            refresh=False,
        )

    def close(self) -> None:
        self.bar.close()


def run(args: argparse.Namespace) -> int:
    from emma.world.file import load_world

    try:
        model = default_model() if args.world is None else load_world(args.world).model()
        old = _old_table(args)
        grid = old[1].grid if old is not None else build_grid(args, model)
        settings = build_settings(args)
        backend = make_backend(args.backend, workers=args.workers, address=args.address)
    except EmmaError as error:
        raise SystemExit(f"emma train: {error}") from None
    target = output_path(args)
    stop = {"asked": False}

    def on_interrupt(signum: int, frame: FrameType | None) -> None:
        if stop["asked"]:
            raise KeyboardInterrupt
        stop["asked"] = True
        print(
            "\nemma train: stopping at the end of this pass (Ctrl-C again to abort)",
            file=sys.stderr,
        )

    previous = signal.signal(signal.SIGINT, on_interrupt)
    bar = _Bar(args.quiet)
    try:
        if old is None:
            table = train_tiled(
                model,
                grid,
                profile=args.profile,
                settings=settings,
                seed=args.seed,
                backend=backend,
                tile_nodes=args.tile_nodes,
                progress=bar,
                cancel=lambda: stop["asked"],
            )
        else:
            table, report = retrain_for_world(
                old[0],
                model,
                old[1],
                profile=args.profile,
                settings=settings,
                seed=args.seed,
                progress=bar,
                cancel=lambda: stop["asked"],
            )
            print(
                f"incremental: {report.invalidated} nodes invalidated, {report.freed} freed, "
                f"{report.blocked} blocked; {report.retrained} retrained against "
                f"{report.fixed} held fixed, {report.kept} kept",
                file=sys.stderr,
            )
    except (CancelledError, KeyboardInterrupt):
        bar.close()
        print("emma train: cancelled; nothing was written", file=sys.stderr)
        return 130
    except EmmaError as error:
        bar.close()
        raise SystemExit(f"emma train: {error}") from None
    finally:
        signal.signal(signal.SIGINT, previous)
    bar.close()
    try:
        path = save_table(table, target)
    except OSError as error:
        raise SystemExit(
            f"emma train: the table was trained but could not be written to {target}: "
            f"{error.strerror or error}; nothing was written"
        ) from None
    stats = table.stats()
    print(
        f"wrote {path}: {stats['n_reached']} of {stats['n_inside']} nodes reached, "
        f"TCP error max {stats['tcp_error_max_in']:.3g} in, neighbour step max "
        f"{stats['neighbour_step_max_deg']:.1f} deg, {table.meta['duration_s']:.1f} s, "
        f"{table.meta['fk_evaluations']:,} FK evaluations",
        file=sys.stderr,
    )
    return 0
