"""`emma serve`: the whole station, one command.

The controller process (spawned and supervised by the station), the FastAPI server
(uvicorn), the viser 3-D UI, the job runner and the active table. The API answers at once
(`/api/v1/health` says "starting" while the kernels compile, motion commands answer 503);
the UI starts once both processes' kernels are ready. Ctrl-C (or SIGTERM) stops it
cleanly: the arm is brought to a stop, running jobs are cancelled and recorded as such,
the controller process exits, exit code 0.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
import os
import signal
import sqlite3
import sys
import threading
import time
from pathlib import Path
from types import FrameType
from typing import Any

import uvicorn
from pydantic import ValidationError

from app.station import Station, freeze_heap


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "serve",
        help="run the station: controller, REST API, 3-D UI and training jobs",
        description=(
            "Run the EMMA station on one port: the 3-D UI at /, REST at /api/v1, docs at "
            "/docs. It prints a one-time login URL for whoever started it. Every flag can "
            "also be set by an environment variable (EMMA_HOST, EMMA_PORT, EMMA_TABLE, "
            "EMMA_DATA, EMMA_TLS_CERT, EMMA_TLS_KEY, EMMA_ALLOWED_HOSTS, ...); flags win. No "
            "secret is taken from the command line: users and tokens come from `emma users`."
        ),
    )
    parser.add_argument("--host", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--port", type=int, help="the station's one port (default 8080)")
    parser.add_argument("--table", help="table to activate at start (default: default)")
    parser.add_argument(
        "--world",
        type=Path,
        help="world model file (TOML): the tank's contents (default: the empty tank)",
    )
    parser.add_argument("--data", type=Path, help="folder for users, audit, jobs and tables")
    parser.add_argument("--tls-cert", type=Path, help="TLS certificate (PEM): serve HTTPS")
    parser.add_argument("--tls-key", type=Path, help="TLS private key (PEM)")
    parser.add_argument(
        "--insecure-http",
        action="store_true",
        default=None,
        help="allow plain HTTP on a non-loopback address (not for a real station)",
    )
    parser.add_argument(
        "--allowed-hosts",
        help="comma-separated host names the station answers to, besides loopback and its own",
    )
    parser.add_argument(
        "--no-ui", dest="ui", action="store_false", default=None, help="do not start the 3-D UI"
    )
    parser.add_argument(
        "--reset-jobs",
        action="store_true",
        help="move a damaged job store aside (kept, renamed) and start a new one",
    )
    parser.add_argument(
        "--accept-audit-damage",
        action="store_true",
        default=None,
        help="start although the audit trail is not as the station left it (what was found "
        "is recorded); without it such a station refuses to start",
    )
    drive = parser.add_argument_group("the drives")
    drive.add_argument(
        "--drive",
        help="'sim' (the default: simulated drives in the controller process) or the drive "
        "controller's OPC UA address, opc.tcp://HOST:PORT (EMMA_DRIVE)",
    )
    drive.add_argument("--drive-cert", type=Path, help="the station's certificate for the link")
    drive.add_argument("--drive-key", type=Path, help="the station's private key (PEM)")
    drive.add_argument(
        "--drive-server-cert", type=Path, help="the drive controller's certificate (trusted)"
    )
    drive.add_argument(
        "--drive-credentials",
        type=Path,
        help="file: the link's user name on line 1, its password on line 2 (or "
        "EMMA_DRIVE_USER and EMMA_DRIVE_PASSWORD)",
    )
    drive.add_argument(
        "--drive-insecure",
        action="store_true",
        default=None,
        help="allow an unencrypted link to a drive controller on another machine",
    )
    parser.add_argument(
        "--foxglove",
        nargs="?",
        const="127.0.0.1:8765",
        metavar="[HOST:]PORT",
        help="serve the recording's channels live to Foxglove on a loopback port (default "
        "127.0.0.1:8765; read-only, no sign-in: never a non-loopback address, tunnel "
        "with SSH instead) (EMMA_FOXGLOVE)",
    )
    parser.add_argument("--log-level", default="info", help="uvicorn log level (default info)")
    parser.set_defaults(handler=run)


def _world_words(station: Any) -> str:
    """The world, for the start-up line: "world example-tank (5 objects, waste), hash ..."."""
    from emma.errors import EmmaError
    from emma.world.file import load_world

    world = station.world
    if world.is_empty:
        words = "world: the empty tank"
    else:
        parts = [f"{len(world.objects)} objects"] + (["a waste surface"] if world.waste else [])
        words = f"world {world.name!r} ({', '.join(parts)}; hash {world.hash[:12]})"
    edited = station.worlds.folder / f"{world.name}.toml"
    try:
        differs = edited.exists() and load_world(edited).hash != world.hash
    except (EmmaError, OSError):
        differs = False
    if differs:  # an engineer's edits of this world, not the file given
        words += f" (edited revision saved at {edited}: --world it to start on it)"
    return words


def _kernel_words() -> str:
    """What the start-up waits for: compiling the kernels (a first start on this machine),
    or loading them from numba's cache."""
    from emma.control.warmup import compiled_here

    if compiled_here():
        return "loading kernels (compiled on an earlier start: about 10 s)…"
    return (
        "compiling kernels: a first start on this machine takes about 1.5 minutes on 2 "
        "idle cores (longer beside other work); later starts about 10 s…"
    )


def _say(message: str) -> None:
    print(f"emma serve: {message}", file=sys.stderr, flush=True)


def _settings_problem(error: ValidationError) -> str:
    # Never echo the inputs: settings may hold paths and names not meant for a log.
    return "; ".join(
        f"{'.'.join(str(p) for p in item['loc']) or 'settings'}: {item['msg']}"
        for item in error.errors(include_input=False)
    )


class _TerminatedError(Exception):
    """SIGTERM, turned into an exception so that the shutdown path runs."""


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise _TerminatedError


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from app.api.main import create_app
    from app.errors import StationError
    from app.settings import load_settings
    from app.station import Station
    from emma.errors import EmmaError

    try:
        settings = load_settings(
            host=args.host,
            port=args.port,
            table=args.table,
            world=args.world,
            data=args.data,
            ui=args.ui,
            tls_cert=args.tls_cert,
            tls_key=args.tls_key,
            insecure_http=args.insecure_http,
            allowed_hosts=args.allowed_hosts,
            accept_audit_damage=args.accept_audit_damage,
            drive=args.drive,
            drive_cert=args.drive_cert,
            drive_key=args.drive_key,
            drive_server_cert=args.drive_server_cert,
            drive_credentials=args.drive_credentials,
            drive_insecure=args.drive_insecure,
            foxglove=args.foxglove,
        )
    except ValidationError as error:
        _say(f"refusing to start: {_settings_problem(error)}")
        return 2
    busy = _port_in_use(settings.host, settings.port)
    if busy is not None:
        _say(
            f"cannot start: port {settings.port} on {settings.host} is in use ({busy}); "
            "stop what uses it, or choose another port with --port (or EMMA_PORT)"
        )
        return 2
    if args.reset_jobs:
        from app.jobs import reset_job_store

        kept = reset_job_store(settings.jobs_db)
        _say(f"job store moved aside to {kept}" if kept else "no job store to reset")
    try:
        station = Station(settings)
    except (EmmaError, StationError, sqlite3.DatabaseError) as error:
        world = f", world {settings.world}" if settings.world else ""
        _say(
            f"cannot start (table {settings.table!r}{world}, data folder {settings.data}): {error}"
        )
        return 2

    logging.basicConfig(level=logging.INFO, format="emma serve: %(message)s")
    _raise_priority()
    for noisy in ("httpx", "websockets", "viser"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    app = create_app(station, ui=settings.ui)
    bring_up = _BringUp(station, settings, app)
    # uvicorn restores this handler after its own shutdown and re-raises the signal into it.
    previous_sigterm = signal.signal(signal.SIGTERM, _on_sigterm)
    from app.door import DoorError, DoorProcess, Limits
    from app.recorder.process import RecorderStartError

    limits = Limits(
        head_timeout_s=settings.door_head_timeout_s,
        body_timeout_s=settings.door_body_timeout_s,
        idle_timeout_s=settings.door_idle_timeout_s,
        per_client=settings.door_connections_per_client,
        ws_message_bytes=WS_MESSAGE_BYTES,
    )
    door = DoorProcess(station, host=settings.host, port=settings.port, limits=limits)
    recorder = None
    try:
        station.start()
        try:
            door.start()
        except DoorError as error:
            _say(f"cannot start: the station's port {settings.port} on {settings.host}: {error}")
            return 2
        station.door = door
        try:
            recorder = _start_recorder(station, settings)
        except RecorderStartError as error:
            _say(f"cannot start the flight recorder: {error}")
            return 2
        _say(_kernel_words())
        bring_up.start()
        config = uvicorn.Config(
            app,
            uds=door.upstream_path,
            log_level=args.log_level,
            timeout_graceful_shutdown=2,
            # The door (its own process) owns the public port, TLS and the client's address.
            proxy_headers=True,
            forwarded_allow_ips="*",
            ws_max_size=WS_MESSAGE_BYTES,
            timeout_keep_alive=5,
        )
        server = _StationServer(config, station)
        base = f"{'https' if settings.tls else 'http'}://{_display_host(settings.host)}:"
        base += str(settings.port)
        station.url = base
        _say(
            f"station {base}/ (REST {base}/api/v1, docs {base}/docs; /api/v1/health says "
            f"'starting' until the kernels are ready), table {station.active_table.name!r}, "
            f"{_world_words(station)}, data folder {settings.data.resolve()}"
        )
        _say(f"sign in (once) at {base}/login?ticket={station.gate.login_ticket()}")
        with contextlib.suppress(KeyboardInterrupt, _TerminatedError):
            server.run()
    finally:
        _say("stopping: bringing the arm to a stop and cancelling running jobs")
        try:
            bring_up.stop()
        finally:
            station.close()
            if recorder is not None:
                recorder.stop()  # after the controller: its last states are recorded
            door.stop()
            signal.signal(signal.SIGTERM, previous_sigterm)
        _say("stopped cleanly")
    return 0


WS_MESSAGE_BYTES = 1024 * 1024
"""Largest websocket message a browser may send (the UI's are a few kB at most)."""
WEB_TIER_NICE = -5
"""The web tier's nice where allowed (root): above other work on the machine, below the
controller's tick (SCHED_FIFO); training workers run at 19."""


def _raise_priority() -> None:
    """Before any thread starts (they inherit it): the web tier serves the e-stop and the
    operator, so it runs ahead of other programs on the machine when it may."""
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, 0, WEB_TIER_NICE)


def _port_in_use(host: str, port: int) -> str | None:
    """Why `port` cannot be bound on `host` now, or None (0: any free port, never busy)."""
    import socket

    if port == 0:
        return None
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as error:
            return error.strerror or str(error)
    return None


class _BringUp:
    """Waits for the kernels in the background (the API answers meanwhile), then starts
    the UI and says where everything is."""

    def __init__(self, station: Station, settings: Any, app: Any) -> None:
        self._station = station
        self._settings = settings
        self._app = app
        self._lock = threading.Lock()
        self._ui: Any = None
        self._thread = threading.Thread(target=self._run, name="emma-bring-up", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        station = self._station
        started = time.monotonic()
        while not station.wait_ready(0.5):
            if station.closing.is_set():
                return
            health = station.controller_health()
            if health.error is not None:
                _say(f"the controller could not start: {health.error}")
                return
        health = station.controller_health()
        _say(
            f"kernels ready in {time.monotonic() - started:.1f} s (controller process "
            f"{health.pid}: {health.warm_up_s or 0:.1f} s; "
            f"web tier: {station.warm_up_s or 0:.1f} s)"
        )
        if not self._settings.ui:
            _say("ready (UI off)")
            return
        from app.ui import start_ui

        with self._lock:
            if station.closing.is_set():
                return
            # viser on a loopback port only the station's gateway reaches (app.ui._gateway).
            with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: its own port
                self._ui = start_ui(station, host="127.0.0.1", port=0)
            self._app.state.ui = self._ui
            station.ui_url = f"{station.url}/"
        freeze_heap()  # the UI's objects too
        _say(f"ready: UI {station.ui_url}")

    def stop(self) -> None:
        """Stop the UI if it runs (before the station closes)."""
        with self._lock:
            ui, self._ui = self._ui, None
        if ui is not None:
            ui.stop()


class _StationServer(uvicorn.Server):
    """uvicorn that tells the station at the first Ctrl-C, so that event streams end at once
    instead of holding the graceful shutdown until its time-out."""

    def __init__(self, config: uvicorn.Config, station: Station) -> None:
        super().__init__(config)
        self._station = station

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        self._station.closing.set()
        super().handle_exit(sig, frame)


def _display_host(host: str) -> str:
    return "127.0.0.1" if host in ("0.0.0.0", "::", "") else host


def _start_recorder(station: Station, settings: Any) -> Any:
    """The flight recorder's process (`app.recorder`), if recording or the live Foxglove
    server is on; `RecorderStartError` if it cannot start (the live server's port)."""
    ring = getattr(station.controller, "ring", None)
    live = settings.foxglove_bind
    if not (settings.recording or live) or ring is None:
        return None
    from app.recorder.process import RecorderConfig, RecorderProcess

    recorder = RecorderProcess(
        RecorderConfig(
            ring.memory,
            station.model,
            settings.recordings_dir if settings.recording else None,
            max_bytes=round(settings.recording_max_gb * 1e9),
            file_bytes=round(settings.recording_file_mb * 1e6),
            file_seconds=settings.recording_file_minutes * 60.0,
            data=settings.data,
            live=live,
        )
    )
    recorder.start()
    station.recorder = recorder
    recorder.world(station.worlds.keep(station.world))
    station.subscribe_world(lambda change: recorder.world(station.worlds.keep(change.world)))
    if settings.recording:
        _say(
            f"recording every state to {settings.recordings_dir.resolve()} (at most "
            f"{settings.recording_max_gb:g} GB, EMMA_RECORDING_MAX_GB)"
        )
    if live is not None:
        _say(
            f"live for Foxglove (read-only) at ws://{_display_host(live[0])}:"
            f"{recorder.live_port}: open it in Foxglove's 'Open connection'"
        )
    return recorder
