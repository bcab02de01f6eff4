"""`emma recordings`: the flight recorder's files, and a window of them cut into one file.

    emma recordings list [--data DIR] [--json]
    emma recordings cut --since ISO --until ISO --out FILE [--data DIR]

Works on `<data>/recordings/` (`--data`, default as `emma serve`), also while the station
runs and records. Times are ISO 8601; one without a zone is UTC.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.recorder.read import FileSummary

TIME_HELP = (
    "an ISO 8601 time, inclusive, e.g. 2026-12-24T23:15:00Z or 2026-12-24T23:15:00.5+01:00; "
    "a time without a zone is UTC"
)


class RefusedError(Exception):
    """What the command cannot do, and what it can (exit 2)."""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "recordings",
        help="list the flight recordings, or cut a window of them into one file",
        description="The flight recorder's MCAP files under <data>/recordings/ (Foxglove "
        "opens each one, and a cut).",
    )
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    listing = actions.add_parser(
        "list", help="each file's times, states and size; the folder's total and cap"
    )
    listing.add_argument("--json", action="store_true", help="a JSON document instead of lines")
    cutting = actions.add_parser(
        "cut",
        help="every message of a window of time into a new MCAP file",
        description="Every message the recordings hold from --since to --until (inclusive), "
        "in log-time order, into a new MCAP file. Times are ISO 8601; a time without a "
        "zone is UTC.",
    )
    cutting.add_argument("--since", required=True, metavar="ISO", help=TIME_HELP)
    cutting.add_argument("--until", required=True, metavar="ISO", help=TIME_HELP)
    cutting.add_argument("--out", required=True, type=Path, help="the new file (never overwritten)")
    for action in (listing, cutting):
        action.add_argument(
            "--data", type=Path, default=None, metavar="DIR", help="the station's data folder"
        )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from app.settings import load_settings

    try:
        settings = load_settings(data=args.data)
        if args.action == "list":
            return _list(settings.recordings_dir, settings.recording_max_bytes, args.json)
        return _cut(settings.recordings_dir, args.since, args.until, args.out)
    except ValidationError as error:
        print(f"emma recordings: the settings are not valid: {error}", file=sys.stderr)
        return 2
    except RefusedError as error:
        print(f"emma recordings: {error}", file=sys.stderr)
        return 2


def _list(folder: Path, cap_bytes: int, as_json: bool) -> int:
    from app.recorder.read import summaries

    files = summaries(folder)
    total = sum(f.bytes for f in files)
    if as_json:
        document = {
            "folder": str(folder),
            "files": [_file_json(f) for f in files],
            "total_bytes": total,
            "cap_bytes": cap_bytes,
            "share": total / cap_bytes,
        }
        print(json.dumps(document, indent=2))
        return 0
    if not folder.is_dir():
        print(f"(no folder {folder}: the recorder makes it as emma serve starts)")
    for k, f in enumerate(files):
        print(_file_line(f, newest=k == len(files) - 1))
    print(
        f"{len(files)} file{'' if len(files) == 1 else 's'}, {total / 1e6:.1f} MB of the "
        f"{cap_bytes / 1e9:g} GB cap ({100 * total / cap_bytes:.1f} % used; "
        f"EMMA_RECORDING_MAX_GB), in {folder}"
    )
    return 0


def _file_json(f: FileSummary) -> dict[str, Any]:
    return {
        "name": f.name,
        "bytes": f.bytes,
        "start": None if f.start is None else iso(f.start),
        "end": None if f.end is None else iso(f.end),
        "duration_s": _duration_s(f),
        "messages": f.messages,
        "states": f.states,
        "complete": f.complete,
    }


def _file_line(f: FileSummary, *, newest: bool) -> str:
    start = "-" if f.start is None else iso(f.start)
    end = "-" if f.end is None else iso(f.end)
    duration = _duration_s(f)
    long = "-" if duration is None else _clock(duration)
    line = f"{f.name}  {start}  {end}  {long:>10}  {f.states:>8} states  {f.bytes / 1e6:8.1f} MB"
    if not f.complete:
        # The file being written has no summary yet either.
        line += "  cut short (or being written)" if newest else "  cut short"
    return line


def _duration_s(f: FileSummary) -> float | None:
    return None if f.start is None or f.end is None else (f.end - f.start).total_seconds()


def _clock(seconds: float) -> str:
    minutes, s = divmod(seconds, 60.0)
    h, m = divmod(int(minutes), 60)
    return f"{h}:{m:02d}:{s:04.1f}"


def iso(at: datetime) -> str:
    """`at` in UTC to the millisecond: 2026-12-24T23:15:00.123Z."""
    return at.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def parse_time(option: str, text: str) -> datetime:
    """`text` (ISO 8601; no zone: UTC) as an aware time, or `RefusedError` naming `option`."""
    try:
        at = datetime.fromisoformat(text)
    except ValueError:
        raise RefusedError(
            f"{option} {text!r} is not an ISO 8601 time: give a date and time such as "
            "2026-12-24T23:15:00Z, 2026-12-24T23:15:00.250 or 2026-12-24T23:15+01:00 "
            "(a time without a zone is UTC)"
        ) from None
    return at if at.tzinfo is not None else at.replace(tzinfo=UTC)


def _cut(folder: Path, since_text: str, until_text: str, out: Path) -> int:
    from app.recorder.read import cut, log_time_of, summaries

    since, until = parse_time("--since", since_text), parse_time("--until", until_text)
    if since >= until:
        raise RefusedError(
            f"--since {iso(since)} is not before --until {iso(until)}: the window runs "
            "from --since to a later --until"
        )
    if not folder.is_dir():
        raise RefusedError(
            f"no recordings folder {folder}: the flight recorder writes there while emma "
            "serve runs (EMMA_RECORDING); give the station's data folder with --data"
        )
    if out.exists():
        raise RefusedError(f"{out} exists: a cut never overwrites a file; name a new one")
    if not out.parent.is_dir():
        raise RefusedError(
            f"the folder of --out, {out.parent}, does not exist: make it first, or name a "
            "file in a folder that does"
        )
    files = [f for f in summaries(folder) if f.start is not None and f.end is not None]
    if not files:
        raise RefusedError(f"no recording in {folder} holds a message yet")
    since_ns = log_time_of(since)
    until_ns = log_time_of(until) + 999  # to the end of the microsecond --until names
    try:
        written = cut([folder / f.name for f in files], since_ns, until_ns, out)
    except FileExistsError:
        raise RefusedError(f"{out} exists: a cut never overwrites a file") from None
    if written == 0:
        out.unlink()
        covered = _covered(files)
        raise RefusedError(
            f"no message from {iso(since)} to {iso(until)}: the recordings cover {covered} "
            "(emma recordings list: each file's times)"
        )
    print(f"wrote {written} messages from {iso(since)} to {iso(until)} (UTC) to {out}")
    return 0


def _covered(files: list[FileSummary]) -> str:
    """The span the recordings hold, with any gap between files of more than a second."""
    spans: list[list[datetime]] = []
    for f in files:
        assert f.start is not None and f.end is not None
        if spans and (f.start - spans[-1][1]).total_seconds() <= 1.0:
            spans[-1][1] = max(spans[-1][1], f.end)
        else:
            spans.append([f.start, f.end])
    return ", ".join(f"{iso(a)} to {iso(b)}" for a, b in spans)
