"""`emma replay`: a recording's 3-D scene with a timeline, read-only, in a viser server of
its own.

emma replay FILE.mcap [--port 8081] [--host 127.0.0.1]

Exit code 2 when the file is missing, not MCAP or holds no state, and when the port is
taken; 0 after Ctrl-C or SIGTERM. Started by the station (`app.replays`), it is given a
key in `EMMA_REPLAY_KEY`: it then lets in only the station's gateway.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any

DEFAULT_PORT = 8081
"""As `app.replay.DEFAULT_PORT` (not imported here: `emma --help` loads no viser)."""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "replay",
        help="replay a flight recording in the 3-D scene (read-only)",
        description="Open a recording (<data>/recordings/*.mcap) in the station's 3-D "
        "scene with a timeline: play, speed, seek, step, jump to stops, faults and "
        "commands. It never commands the arm.",
    )
    parser.add_argument("file", type=Path, metavar="FILE.mcap", help="the recording")
    parser.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help=f"viser's port (default {DEFAULT_PORT})"
    )
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default loopback only)"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from app.replay import ReplayApp, ReplayError, open_recording
    from app.ui._connections import REPLAY_KEY_ENV, REPLAY_PARENT_ENV

    parent = _parent(os.environ.pop(REPLAY_PARENT_ENV, None))

    if not 0 <= args.port <= 65535:
        print(f"emma replay: --port {args.port}: a port is 0 to 65535", file=sys.stderr)
        return 2
    try:
        recording = open_recording(args.file, on_copy=_say_copying)
    except ReplayError as error:
        print(f"emma replay: {error}", file=sys.stderr)
        return 2
    try:
        try:
            key = os.environ.pop(REPLAY_KEY_ENV, None) or None
            app = ReplayApp(recording, host=args.host, port=args.port, key=key)
        except ReplayError as error:
            print(f"emma replay: {error}", file=sys.stderr)
            return 2
        whole = "" if recording.complete else ", cut short (its recorder was killed)"
        print(
            f"REPLAY (not live) of {recording.path.name}: {len(recording)} states, "
            f"{recording.duration_s:.1f} s{whole}\n"
            f"  http://{_url_host(args.host)}:{app.port}/   Ctrl-C to stop",
            flush=True,
        )
        # Started by a station (it named itself): it ends with the station, even one
        # killed outright (then this process is handed to another parent).
        _wait_for_a_stop(parent=parent)
        app.stop()
        return 0
    finally:
        recording.close()


def _say_copying(path: Path) -> None:
    print(
        f"emma replay: {path.name} has no index (its recorder was killed): reading its whole "
        "chunks into an indexed copy first (some 20 s an hour of recording)",
        file=sys.stderr,
        flush=True,
    )


def _parent(text: str | None) -> int | None:
    """The station's process id that started this replay (`EMMA_REPLAY_PARENT`), or None."""
    try:
        return int(text) if text else None
    except ValueError:
        return None


def _wait_for_a_stop(parent: int | None = None) -> None:
    """Wait for Ctrl-C or SIGTERM, or for process `parent` to be this one's parent no
    longer (it died)."""
    done = threading.Event()
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: done.set())
    while not done.wait(0.5):
        if parent is not None and os.getppid() != parent:
            print("emma replay: the station that started it is gone: stopping", file=sys.stderr)
            return


def _url_host(host: str) -> str:
    if host in ("0.0.0.0", "::", ""):
        return "127.0.0.1"
    return f"[{host}]" if ":" in host else host
