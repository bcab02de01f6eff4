"""`emma export-urdf PATH`: write the default model as URDF (metres by default)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from emma import default_model
from emma.arm.urdf import to_urdf, write_urdf


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "export-urdf",
        help="write the arm as URDF (20 joints, mimic joints for the couplings)",
        description=(
            "Write the default EMMA model as URDF: the 20 joints in SPEC order, <mimic> "
            "joints for the stage couplings and the jaws, capsule geometry, and one link per "
            "chain point. Lengths are metres unless --units ft."
        ),
    )
    parser.add_argument("path", metavar="PATH", help="file to write, or - for standard output")
    parser.add_argument(
        "--units",
        choices=("m", "ft"),
        default="m",
        help="length unit of the file: m (the URDF convention, default) or ft (the model's)",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    model = default_model()
    if args.path == "-":
        sys.stdout.write(to_urdf(model, units=args.units))
        return 0
    try:
        target = write_urdf(model, args.path, units=args.units)
    except OSError as error:
        # The messages of write_urdf say what is wrong; the OS's own say it for the rest.
        reason = error.args[0] if len(error.args) == 1 else error.strerror
        raise SystemExit(f"emma export-urdf: cannot write {args.path}: {reason}") from None
    print(f"wrote {target} ({args.units}, {len(model.arm.joints)} joints)", file=sys.stderr)
    return 0
