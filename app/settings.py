"""The station's settings: one typed, frozen object built when the app starts.

Every field can be set by an environment variable `EMMA_<FIELD>` (for example
`EMMA_HOST`, `EMMA_PORT`, `EMMA_TLS_CERT`, `EMMA_TABLE`, `EMMA_DATA`,
`EMMA_MAX_RUNNING_JOBS`, `EMMA_MAX_GRID_NODES`, `EMMA_OPERATOR_TIMEOUT_S`); keyword
arguments win over the environment, so tests and `emma serve` flags override both. Nothing
is built at import time: call `load_settings()` (or `Settings(...)`) where the app starts.
"""

from __future__ import annotations

import ipaddress
import os
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

if TYPE_CHECKING:
    from app.drive.config import DriveConfig

# The committed tables live next to the packages, so a fresh clone finds them from any folder.
COMMITTED_TABLES_DIR = Path(__file__).resolve().parent.parent / "tables"


def is_loopback(host: str) -> bool:
    """True when `host` only accepts connections from this machine."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        # A host name other than localhost may resolve to anything: treat it as exposed.
        return False


class NotLoopbackError(ValueError):
    """The live server was asked to bind an address that is not loopback."""


def check_loopback(host: str) -> str:
    """`host` if it is a loopback address (127.0.0.0/8, ::1, localhost); else
    `NotLoopbackError` saying why and what to do instead."""
    if not is_loopback(host):
        raise NotLoopbackError(
            f"the live Foxglove server binds loopback only (127.0.0.1, ::1 or localhost), "
            f"not {host!r}: it is read-only and asks for no sign-in, so it must not be "
            f"reachable from the network; watch from elsewhere through an SSH tunnel "
            f"(ssh -L 8765:127.0.0.1:8765 <station>)"
        )
    return host


class Settings(BaseSettings):
    """Settings of one station process (API, UI, job runner). Frozen once built."""

    model_config = SettingsConfigDict(env_prefix="EMMA_", frozen=True, extra="forbid")

    host: str = Field(default="127.0.0.1", description="Address the station binds.")
    port: int = Field(
        default=8080,
        ge=0,
        le=65535,
        description="The one port of the station: UI at /, REST at /api/v1, docs at /docs.",
    )
    ui: bool = Field(default=True, description="Start the viser 3-D UI with `emma serve`.")
    allowed_hosts: Annotated[tuple[str, ...], NoDecode] = Field(
        default=(),
        description=(
            "Host names a request may carry in its Host header, besides the loopback names "
            "and the bound address (DNS rebinding protection); comma-separated in "
            "EMMA_ALLOWED_HOSTS."
        ),
    )
    tls_cert: Path | None = Field(default=None, description="TLS certificate (PEM).")
    tls_key: Path | None = Field(default=None, description="TLS private key (PEM).")
    insecure_http: bool = Field(
        default=False,
        description="Allow plain HTTP on a non-loopback address (not for a real station).",
    )
    session_ttl_s: float = Field(
        default=12 * 3600.0, gt=0.0, le=7 * 24 * 3600.0, description="How long a sign-in lasts."
    )
    table: str = Field(default="default", description="Table activated at start.")
    world: Path | None = Field(
        default=None,
        description=(
            "World model file (TOML): the tank's contents, objects and the waste surface. "
            "Default: the empty tank."
        ),
    )
    data: Path = Field(
        default=Path("data"), description="Folder for the job database and trained tables."
    )
    tables_dir: Path = Field(
        default=COMMITTED_TABLES_DIR, description="Folder of the committed (read-only) tables."
    )
    rate_hz: float = Field(default=50.0, gt=0.0, le=1000.0, description="Controller rate.")
    operator_timeout_s: float = Field(
        default=1.0,
        ge=0.2,
        le=10.0,
        description=(
            "The controlling browser's page silent this long (it stopped answering the UI's "
            "probe, or closed): controlled stop."
        ),
    )
    link_timeout_s: float = Field(
        default=0.5,
        ge=0.1,
        le=10.0,
        description=(
            "The station silent this long (no heartbeat to the controller process) while "
            "the arm may move: the controller makes a controlled stop."
        ),
    )
    late_tick_ms: float = Field(
        default=30.0,
        gt=0.0,
        le=1000.0,
        description="A controller tick this long after the previous one is late (counted, logged).",
    )
    plan_delay_s: float = Field(
        default=0.0,
        ge=0.0,
        le=10.0,
        description=(
            "Tests and benchmarks only: an artificial delay of every robotic plan in the "
            "controller process (shows that a slow plan holds up neither ticks nor stops)."
        ),
    )
    command_timeout_s: float = Field(
        default=10.0,
        gt=0.0,
        le=120.0,
        description=(
            "A command the controller has not answered in this long is cancelled there "
            "(its answer then says whether it took effect); one whose cancel is not "
            "answered within 2 s more stops the arm (e-stop)."
        ),
    )
    ik_concurrency: int = Field(
        default_factory=lambda: min(4, max(1, (os.cpu_count() or 2) - 1)),
        ge=1,
        le=64,
        description=(
            "Worker processes for bulk IK queries (POST /ik): that many are solved at "
            "once, up to 8 more wait, and the next is answered 429 with Retry-After."
        ),
    )
    eager_workers: bool = Field(
        default=True,
        description=(
            "Start the worker processes of the heavy work with the station (False: each "
            "lane on its first call; tests that never use a lane skip it)."
        ),
    )
    plan_workers: int = Field(
        default=1,
        ge=1,
        le=16,
        description=(
            "Worker processes for planning (POST /plan, the UI's previews, sweep rasters); "
            "up to 8 more wait, then 429."
        ),
    )
    confirm_distance_ft: float = Field(
        default=3.0,
        gt=0.0,
        le=100.0,
        description="A UI target farther than this from the TCP is previewed and waits for Go.",
    )
    confirm_angle_deg: float = Field(
        default=10.0,
        gt=0.0,
        le=360.0,
        description="A UI joint move larger than this is previewed and waits for Go.",
    )
    max_running_jobs: int = Field(
        default=1, ge=1, le=64, description="Training jobs that run at once; others queue."
    )
    max_queued_jobs: int = Field(
        default=8, ge=0, le=1000, description="Jobs that may wait; beyond that, 409."
    )
    max_grid_nodes: int = Field(
        default=25_000, ge=1, le=1_000_000, description="Largest grid a training job may have."
    )
    ray_address: str | None = Field(
        default=None,
        min_length=1,
        max_length=200,
        description="The Ray cluster training jobs may use with backend 'ray' ('auto', "
        "'ray://host:port' or 'host:port'; 'local': a cluster of this machine's cores started "
        "per job). None: jobs may not use Ray. A request never names a cluster itself.",
    )
    door_head_timeout_s: float = Field(
        default=10.0,
        gt=0.0,
        le=300.0,
        description="A request's head must arrive within this (a slow client is cut off).",
    )
    door_body_timeout_s: float = Field(
        default=30.0, gt=0.0, le=600.0, description="A request's body must arrive within this."
    )
    door_idle_timeout_s: float = Field(
        default=5.0,
        gt=0.0,
        le=600.0,
        description="A keep-alive connection with no request for this long is closed.",
    )
    door_connections_per_client: int = Field(
        default=256,
        ge=1,
        le=100_000,
        description=(
            "Open connections one client address may hold; beyond, requests are answered "
            "503 (an e-stop never is)."
        ),
    )
    drive: str = Field(
        default="sim",
        min_length=1,
        max_length=300,
        description="The arm's drives: 'sim' (simulated, in the controller process) or the "
        "drive controller's OPC UA address, opc.tcp://HOST:PORT.",
    )
    drive_cert: Path | None = Field(
        default=None, description="The station's OPC UA certificate for the drive link."
    )
    drive_key: Path | None = Field(
        default=None, description="The station's private key for the drive link (PEM)."
    )
    drive_server_cert: Path | None = Field(
        default=None, description="The drive controller's certificate, trusted by file."
    )
    drive_credentials: Path | None = Field(
        default=None,
        description="A file with the drive link's user name (first line) and password "
        "(second line).",
    )
    drive_user: str | None = Field(
        default=None, max_length=200, description="The drive link's user name."
    )
    drive_password: SecretStr | None = Field(
        default=None, description="The drive link's password (EMMA_DRIVE_PASSWORD only)."
    )
    drive_feedback_timeout_ms: float = Field(
        default=35.0,
        ge=10.0,
        le=1000.0,
        description="No fresh feedback from the drives for this long: the drive link is lost "
        "(the arm stops, motion is refused until the link is back and a reset). The default "
        "stops within 3 ticks of a stall on a local link; a slow network needs more.",
    )
    drive_insecure: bool = Field(
        default=False,
        description="Allow an unencrypted, anonymous link to a drive controller that is not "
        "on this machine (not for a real arm).",
    )
    recording: bool = Field(
        default=True,
        description="The flight recorder: every published controller state written to MCAP "
        "files under <data>/recordings/ (off the tick, in a process of its own).",
    )
    recording_max_gb: float = Field(
        default=10.0,
        gt=0.0,
        le=100_000.0,
        description="The recordings' total size (GB); past it the oldest files are removed "
        "(each said in the log).",
    )
    recording_file_mb: float = Field(
        default=256.0,
        ge=1.0,
        le=100_000.0,
        description="A recording file this large (MB) is closed and a new one started.",
    )
    recording_file_minutes: float = Field(
        default=60.0,
        gt=0.0,
        le=10_080.0,
        description="A recording file this old (minutes) is closed and a new one started.",
    )
    foxglove: str | None = Field(
        default=None,
        description="Serve the recording's channels live to Foxglove (its WebSocket "
        "protocol) on [HOST:]PORT, loopback only (read-only, no sign-in: reach it from "
        "elsewhere through an SSH tunnel). `emma serve --foxglove` alone: 127.0.0.1:8765.",
    )
    accept_audit_damage: bool = Field(
        default=False,
        description=(
            "Start although the audit trail is not as the station left it (trimmed, "
            "edited, its head or its store gone): the station records what it found and "
            "goes on from there. Without it such a station refuses to start (exit 2)."
        ),
    )
    cancel_grace_s: float = Field(
        default=10.0,
        gt=0.0,
        description="How long a cancelled worker may take to stop before it is terminated.",
    )

    @field_validator("allowed_hosts", mode="before")
    @classmethod
    def _split_hosts(cls, value: Any) -> Any:
        if isinstance(value, str):
            return tuple(part.strip().lower() for part in value.split(",") if part.strip())
        return value

    @model_validator(mode="after")
    def _refuse_exposed_plain_http(self) -> Settings:
        if (self.tls_cert is None) != (self.tls_key is None):
            raise ValueError("TLS needs both a certificate (--tls-cert) and a key (--tls-key)")
        for path in (self.tls_cert, self.tls_key):
            if path is not None and not path.is_file():
                raise ValueError(f"TLS file {path} does not exist")
        self.drive_config  # noqa: B018  (checked now: a clear error before anything starts)
        self.foxglove_bind  # noqa: B018  (the same)
        if not is_loopback(self.host) and not self.tls and not self.insecure_http:
            raise ValueError(
                f"host {self.host!r} is not a loopback address: serving it needs TLS "
                "(--tls-cert and --tls-key), or --insecure-http to accept plain HTTP, or "
                "bind 127.0.0.1"
            )
        return self

    @property
    def foxglove_bind(self) -> tuple[str, int] | None:
        """The live Foxglove server's (host, port), or None; ValueError if `foxglove` is
        not [HOST:]PORT on a loopback address."""
        if self.foxglove is None:
            return None
        host, _, port_text = self.foxglove.rpartition(":")
        host = host.strip("[]") or "127.0.0.1"
        try:
            port = int(port_text)
        except ValueError:
            port = -1
        if not 0 <= port <= 65535:
            raise ValueError(
                f"--foxglove {self.foxglove!r}: give [HOST:]PORT, a port 0 to 65535 "
                "(0: any free one), e.g. 8765 or 127.0.0.1:8765"
            )
        return check_loopback(host), port

    @property
    def recordings_dir(self) -> Path:
        """Where the flight recorder writes (`<data>/recordings`)."""
        return self.data / "recordings"

    @property
    def recording_max_bytes(self) -> int:
        """The recordings' cap in bytes (`recording_max_gb`)."""
        return round(self.recording_max_gb * 1e9)

    @property
    def drive_config(self) -> DriveConfig:
        """The drives, checked (`ValueError` with what is wrong)."""
        from app.drive.config import drive_config

        password = None if self.drive_password is None else self.drive_password.get_secret_value()
        return drive_config(
            self.drive,
            certificate=self.drive_cert,
            private_key=self.drive_key,
            server_certificate=self.drive_server_cert,
            credentials=self.drive_credentials,
            user=self.drive_user,
            password=password,
            insecure=self.drive_insecure,
        )

    @property
    def tls(self) -> bool:
        """True when the station serves HTTPS."""
        return self.tls_cert is not None

    @property
    def store_path(self) -> Path:
        """The station's SQLite: users, tokens, sessions, the audit trail."""
        return self.data / "station.sqlite3"

    @property
    def data_tables_dir(self) -> Path:
        """Where finished training jobs write their tables."""
        return self.data / "tables"

    @property
    def jobs_db(self) -> Path:
        """The SQLite file of the job records."""
        return self.data / "jobs.sqlite3"


def load_settings(**overrides: Any) -> Settings:
    """Settings from the environment, with `overrides` (None values ignored) on top."""
    return Settings(**{key: value for key, value in overrides.items() if value is not None})
