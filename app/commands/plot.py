"""`emma plot TABLE`: PNG pictures of a table (TCP error, penalty, reached, arms).

emma plot default                # tables/default.npz -> plots/default-*.png
emma plot path/to/table.npz --out /tmp/pictures
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from emma import EmmaError, default_model
from emma.tables.plotting import PANELS, write_pngs
from emma.tables.table import load_table


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "plot",
        help="write PNG pictures of a table",
        description=(
            "Write TABLE-error.png (TCP error per node), TABLE-penalty.png (largest joint "
            "step to a neighbour), TABLE-reached.png (reached nodes and why not), "
            "TABLE-arms.png (a few configurations over the tank) and TABLE.png (all four)."
        ),
    )
    parser.add_argument("table", metavar="TABLE", help="a table name in tables/ or a path")
    parser.add_argument(
        "--out", type=Path, default=Path("plots"), metavar="DIR", help="folder (default plots/)"
    )
    parser.set_defaults(handler=run)


def resolve(name: str) -> Path:
    """A path as given if it exists, else the committed or trained table of that name."""
    from app.settings import COMMITTED_TABLES_DIR

    path = Path(name)
    if path.exists() or "/" in name or name.endswith(".npz"):
        return path
    for folder in (COMMITTED_TABLES_DIR, Path("data") / "tables"):
        candidate = folder / f"{name}.npz"
        if candidate.exists():
            return candidate
    return COMMITTED_TABLES_DIR / f"{name}.npz"


def run(args: argparse.Namespace) -> int:
    model = default_model()
    path = resolve(args.table)
    try:
        table = load_table(path, model)
    except EmmaError as error:
        raise SystemExit(f"emma plot: {error}") from None
    written = write_pngs(table, model, args.out, path.stem)
    for file in written:
        print(file)
    print(f"emma plot: wrote {len(written)} PNGs ({', '.join(PANELS)}, overview)", file=sys.stderr)
    return 0
