"""`emma drive-sim`: the arm's drive controller, simulated, as an OPC UA server.

It stands in for the PLC beside the tank so that the whole chain (browser, web tier,
controller process, network, drives) runs on one machine: `emma drive-sim` in one shell,
`emma serve --drive opc.tcp://127.0.0.1:4840` in another. Its address space is
`app.drive.nodes` (docs/drive-link.md); its faults are injected through the methods of
`EmmaArm.Simulation`. Bad options exit with code 2 and say what is allowed.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "drive-sim",
        help="simulate the arm's drive controller (an OPC UA server) for `serve --drive`",
        description=(
            "Serve a simulated EMMA drive controller over OPC UA: the arm's dynamics, its "
            "own watchdog, brakes and injectable faults. Plain (no security) on a loopback "
            "address; Basic256Sha256 SignAndEncrypt with --cert and --key (or "
            "--generate-cert) anywhere else."
        ),
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=4840, help="port (default 4840)")
    parser.add_argument(
        "--watchdog-ms",
        type=float,
        default=100.0,
        help="no fresh setpoint for this long stops the arm (default 100)",
    )
    parser.add_argument(
        "--encoder-counts",
        type=int,
        default=2**18,
        help="encoder counts per turn (default 262144)",
    )
    parser.add_argument(
        "--state", type=Path, help="file that keeps the arm's angles across restarts"
    )
    parser.add_argument("--cert", type=Path, help="the simulator's certificate (PEM or DER)")
    parser.add_argument("--key", type=Path, help="the simulator's private key (PEM)")
    parser.add_argument(
        "--generate-cert",
        type=Path,
        metavar="DIR",
        help="make a self-signed certificate and key for the simulator and one for the "
        "station in DIR (kept if there), and serve encrypted with them",
    )
    parser.add_argument(
        "--trust",
        type=Path,
        help="the client certificate (or a folder of them) allowed to connect; with "
        "--generate-cert, the station's generated one",
    )
    parser.add_argument(
        "--users",
        type=Path,
        help="file of 'name:password' lines: only these users may connect (needs --cert)",
    )
    parser.add_argument(
        "--export-nodeset",
        type=Path,
        metavar="FILE",
        help="write the address space as NodeSet2 XML to FILE and exit",
    )
    parser.set_defaults(handler=run)


def _say(message: str) -> None:
    print(f"emma drive-sim: {message}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    import logging

    from app.drive.certificates import CertificateError, make_certificates
    from app.drive.simulator import DriveSimulator, ServerSecurity
    from app.settings import is_loopback
    from emma import default_model
    from emma.drive.dynamics import DriveSettings
    from emma.errors import ConfigurationError

    if not 0 < args.port <= 65535:
        _say(f"--port must be 1 to 65535; got {args.port}")
        return 2
    try:
        settings = DriveSettings(
            watchdog_s=args.watchdog_ms / 1000, encoder_counts=args.encoder_counts
        )
    except ConfigurationError as error:
        _say(f"refusing to start: {error}")
        return 2
    security = None
    try:
        if args.generate_cert is not None:
            made = make_certificates(args.generate_cert, host=args.host)
            args.cert, args.key = made.server_certificate, made.server_key
            args.trust = args.trust or made.client_certificate
            _say(
                f"certificates in {args.generate_cert}: the station's --drive-cert "
                f"{made.client_certificate} --drive-key {made.client_key} "
                f"--drive-server-cert {made.server_certificate}"
            )
        if (args.cert is None) != (args.key is None):
            _say("--cert and --key go together")
            return 2
        users = None if args.users is None else _read_users(args.users)
        if args.cert is not None:
            for what, path in (("--cert", args.cert), ("--key", args.key)):
                if not path.is_file():
                    _say(f"{what}: no such file {str(path)!r}")
                    return 2
            if args.trust is not None and not args.trust.exists():
                _say(f"--trust: no such file or folder {str(args.trust)!r}")
                return 2
            security = ServerSecurity(args.cert, args.key, users, args.trust)
        elif users is not None:
            _say("--users needs --cert and --key: a password is never sent unencrypted")
            return 2
    except (CertificateError, ValueError, OSError) as error:
        _say(f"refusing to start: {error}")
        return 2
    if security is None and not is_loopback(args.host):
        _say(
            f"refusing to serve {args.host} unencrypted: give --cert and --key (or "
            "--generate-cert DIR), or bind 127.0.0.1"
        )
        return 2
    logging.basicConfig(level=logging.WARNING, format="emma drive-sim: %(message)s")
    logging.getLogger("emma.drive-sim").setLevel(logging.INFO)
    for noisy in ("asyncua",):
        logging.getLogger(noisy).setLevel(logging.ERROR)
    simulator = DriveSimulator(
        default_model(),
        host=args.host,
        port=args.port,
        settings=settings,
        state_file=args.state,
        security=security,
    )
    try:
        return asyncio.run(_serve(simulator, args.export_nodeset))
    except OSError as error:
        _say(f"cannot serve {simulator.url}: {error.strerror or error}")
        return 2


async def _serve(simulator: Any, export: Path | None) -> int:
    await simulator.start()
    try:
        if export is not None:
            await simulator.export_nodeset(export)
            _say(f"address space written to {export}")
            return 0
        _say(f"serving the drive controller at {simulator.url} (Ctrl-C stops it)")
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError):
                loop.add_signal_handler(sig, stop.set)
        await stop.wait()
        return 0
    finally:
        await simulator.stop()


def _read_users(path: Path) -> dict[str, str]:
    users: dict[str, str] = {}
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        name, sep, password = line.partition(":")
        if not sep or not name.strip() or not password:
            raise ValueError(f"--users {path}, line {number}: expected 'name:password'")
        users[name.strip()] = password
    if not users:
        raise ValueError(f"--users {path} names no user")
    return users
