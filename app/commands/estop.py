"""`emma estop`: stop the arm from a shell, on the controller's own e-stop path.

The datagram goes straight to the controller process of the station that serves the data
folder (`--data`, default `data`, the same as `emma serve`'s): it needs neither the web
tier nor a credential, and it works while the API is busy or hung. It waits for the
controller's answer that the stop is latched.
"""

from __future__ import annotations

import argparse
import getpass
import socket
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "estop",
        help="e-stop the arm now (straight to the controller process, no API needed)",
        description=(
            "Send a latched software e-stop to the controller of the station serving the "
            "data folder, and wait until it is latched. Reset it from the UI or with "
            "POST /api/v1/reset."
        ),
    )
    parser.add_argument(
        "--data",
        type=Path,
        default=None,
        help="the station's data folder (default: EMMA_DATA or ./data, as emma serve)",
    )
    parser.add_argument("--reason", default="from a shell", help="why (shown in the stop reasons)")
    parser.add_argument(
        "--timeout", type=float, default=1.0, help="seconds to wait for the answer (default 1)"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from app.control.messages import EstopAck, EstopRequest, estop_address
    from app.settings import load_settings

    data = args.data if args.data is not None else load_settings().data
    if not (args.timeout > 0):
        print("emma estop: --timeout must be a positive number of seconds", file=sys.stderr)
        return 2
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as sock:
        sock.bind("")  # an address of our own (abstract, chosen by the kernel) for the answer
        sock.settimeout(args.timeout)
        try:
            request = EstopRequest(args.reason, getpass.getuser())
            sock.sendto(request.encode(), estop_address(data))
            answer = EstopAck.decode(sock.recv(1024))
        except (ConnectionRefusedError, FileNotFoundError):
            print(
                f"emma estop: no controller serves data folder {data} (is `emma serve --data "
                f"{data}` running on this machine?)",
                file=sys.stderr,
            )
            return 1
        except TimeoutError:
            print(
                f"emma estop: sent, but the controller did not answer within {args.timeout:g} s",
                file=sys.stderr,
            )
            return 1
    print(f"e-stop latched by the controller (process {answer.pid}) at tick {answer.tick}")
    return 0
