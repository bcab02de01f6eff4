"""`emma audit`: read and check the station's audit trail.

emma audit verify              # exit 0 when intact, 1 with the first bad record
emma audit list [--user U] [--kind K] [--since ISO] [--limit N] [--csv]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "audit",
        help="verify or list the audit trail",
        description="The hash-chained record of every command and sign-in.",
    )
    parser.add_argument("--data", type=Path, default=None, help="the station's data folder")
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    actions.add_parser("verify", help="check every record, link and the head")
    listing = actions.add_parser("list", help="records, newest first")
    listing.add_argument("--user")
    listing.add_argument("--kind")
    listing.add_argument("--since", help="ISO 8601 UTC, inclusive")
    listing.add_argument("--until", help="ISO 8601 UTC, inclusive")
    listing.add_argument("--limit", type=int, default=50)
    listing.add_argument("--csv", action="store_true", help="CSV instead of lines")
    listing.add_argument(
        "--requests", action="store_true", help="also each command's request (written ahead)"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from app.access.audit import AuditTrail, to_csv
    from app.settings import load_settings

    data = Path(args.data if args.data is not None else load_settings().data)
    if not (data / "station.sqlite3").exists():
        print(f"emma audit: no station data in {data}", file=sys.stderr)
        return 2
    trail = AuditTrail(data)
    try:
        if args.action == "verify":
            result = trail.verify()
            if result.ok:
                print(f"audit trail intact: {result.records} records")
                return 0
            print(f"audit trail BROKEN: {result.problem}", file=sys.stderr)
            return 1
        if args.limit < 1:
            print("emma audit: --limit must be at least 1", file=sys.stderr)
            return 2
        records = trail.query(
            since=args.since,
            until=args.until,
            user=args.user,
            kind=args.kind,
            limit=args.limit,
            requests=args.requests,
        )
        if args.csv:
            sys.stdout.write(to_csv(records))
            return 0
        for r in records:
            who = f"{r.user} ({r.role})" if r.user else "not signed in"
            why = f" — {r.reason}" if r.reason else ""
            print(f"{r.seq:6d} {r.at} {who} {r.source}/{r.client or '-'} {r.kind} "
                  f"{json.dumps(r.params, sort_keys=True)} {r.outcome}{why}")  # fmt: skip
        return 0
    finally:
        trail.close()
