"""Which drives the station commands, checked before anything starts.

`emma serve --drive sim` (the default) keeps the simulated plant inside the controller
process; `--drive opc.tcp://HOST:PORT` (or `EMMA_DRIVE`) makes the controller an OPC UA
client of the drive controller there. A link that leaves this machine must be encrypted
(Basic256Sha256, SignAndEncrypt: `--drive-cert`, `--drive-key`, `--drive-server-cert`)
unless `--drive-insecure`. The user name and password come from `EMMA_DRIVE_USER` and
`EMMA_DRIVE_PASSWORD` or from a file (`--drive-credentials`: the user name on its first
line, the password on its second), never from the command line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import urlsplit

from app.settings import is_loopback
from emma.errors import ConfigurationError

if TYPE_CHECKING:
    from app.drive.client import OpcUaDrive


class DriveAddressError(ConfigurationError):
    """A drive address, certificate or credential that cannot be used (exit code 2)."""


def parse_drive_url(url: str) -> tuple[str, int]:
    """`opc.tcp://HOST:PORT` checked: (host, port)."""
    parts = urlsplit(url.strip())
    if parts.scheme != "opc.tcp":
        raise DriveAddressError(f"a drive address is opc.tcp://HOST:PORT or sim; got {url!r}")
    try:
        port = parts.port or 4840
    except ValueError:
        raise DriveAddressError(f"the drive address {url!r}: its port is not 1-65535") from None
    if not parts.hostname:
        raise DriveAddressError(f"the drive address {url!r} names no host")
    return parts.hostname, port


@dataclass(frozen=True)
class DriveConfig:
    """The drives, as the controller process opens them (plain data: it is pickled)."""

    url: str = "sim"
    certificate: Path | None = None
    private_key: Path | None = None
    server_certificate: Path | None = None
    user: str | None = None
    password: str | None = field(default=None, repr=False)
    insecure: bool = False

    @property
    def kind(self) -> str:
        return "sim" if self.url == "sim" else "opcua"

    def describe(self) -> str:
        """For the start-up line and /health: no credential in it."""
        if self.kind == "sim":
            return "the simulated drives (in process)"
        how = "encrypted (Basic256Sha256)" if self.certificate else "unencrypted"
        who = f", user {self.user!r}" if self.user else ""
        return f"the drive controller at {self.url} ({how}{who})"


def drive_config(
    url: str,
    *,
    certificate: Path | None = None,
    private_key: Path | None = None,
    server_certificate: Path | None = None,
    credentials: Path | None = None,
    user: str | None = None,
    password: str | None = None,
    insecure: bool = False,
) -> DriveConfig:
    """The drive settings checked: a clear `DriveAddressError` for whatever is wrong."""
    url = url.strip()
    if url == "sim":
        given = [certificate, private_key, server_certificate, credentials, user]
        if any(v is not None for v in given):
            raise DriveAddressError(
                "drive certificates and credentials are for --drive opc.tcp://HOST:PORT; "
                "the simulated drives take none"
            )
        return DriveConfig()
    host, port = parse_drive_url(url)
    paths = {
        "--drive-cert": certificate,
        "--drive-key": private_key,
        "--drive-server-cert": server_certificate,
    }
    given_paths = [name for name, path in paths.items() if path is not None]
    if given_paths and len(given_paths) != 3:
        missing = [name for name in paths if name not in given_paths]
        raise DriveAddressError(
            f"an encrypted drive link needs --drive-cert, --drive-key and "
            f"--drive-server-cert; missing {', '.join(missing)}"
        )
    for name, path in paths.items():
        if path is not None:
            _check_pem_or_der(name, path)
    if credentials is not None:
        user, password = _read_credentials(credentials)
    if (user is None) != (password is None):
        raise DriveAddressError(
            "a drive user needs a password (EMMA_DRIVE_USER with EMMA_DRIVE_PASSWORD, or a "
            "--drive-credentials file)"
        )
    if user is not None and not given_paths and not is_loopback(host):
        raise DriveAddressError(
            "a drive password is never sent unencrypted off this machine: give the "
            "certificates (--drive-cert, --drive-key, --drive-server-cert)"
        )
    if not given_paths and not insecure and not is_loopback(host):
        raise DriveAddressError(
            f"the drive controller at {host} is not on this machine: the link must be "
            "encrypted (--drive-cert, --drive-key, --drive-server-cert) or allowed "
            "unencrypted with --drive-insecure"
        )
    return DriveConfig(
        url=f"opc.tcp://{host}:{port}",
        certificate=certificate,
        private_key=private_key,
        server_certificate=server_certificate,
        user=user,
        password=password,
        insecure=insecure,
    )


def _check_pem_or_der(name: str, path: Path) -> None:
    try:
        head = Path(path).read_bytes()[:64]
    except OSError as error:
        raise DriveAddressError(f"{name}: cannot read {str(path)!r} ({error.strerror})") from None
    if not (head.startswith(b"-----BEGIN") or head[:1] == b"\x30"):
        raise DriveAddressError(f"{name}: {str(path)!r} is not a PEM or DER certificate or key")


def _read_credentials(path: Path) -> tuple[str, str]:
    try:
        lines = Path(path).read_text().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise DriveAddressError(
            f"--drive-credentials: cannot read {str(path)!r}: {error}"
        ) from None
    if len(lines) < 2 or not lines[0].strip():
        raise DriveAddressError(
            f"--drive-credentials: {str(path)!r} must hold the user name on its first line "
            "and the password on its second"
        )
    return lines[0].strip(), lines[1]


def open_drive(
    config: DriveConfig, *, rate_hz: float = 50.0, feedback_timeout_s: float = 0.035
) -> OpcUaDrive | None:
    """The controller's drive for `config` (None: the default simulated drive), at the
    loop's `rate_hz`: as many setpoints may be unanswered at once as the feedback timeout
    allows (at least 8), so that the feedback timeout alone says how late is too late."""
    if config.kind == "sim":
        return None
    from app.drive.client import OpcUaDrive

    in_flight = max(8, math.ceil(feedback_timeout_s * rate_hz) + 2)
    return OpcUaDrive(config, max_in_flight=in_flight)
