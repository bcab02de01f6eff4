"""Everything that crosses the boundary between the station and its controller process.

Three paths, each chosen for what it carries:

- **Commands** (`Call` -> `Reply`, plus `SetTable`, `Shutdown`) go over a duplex
  `multiprocessing` pipe: ordered, request and answer, the controller's own exceptions
  pickled back. The controller process serves them on its command thread, which also
  plans robotic targets; the tick never reads this pipe.
- **The state** goes the other way through shared memory (`app.control.board`): the tick
  writes the latest state into one of two slots and never waits for a reader; the station
  reads the latest whenever it likes. One byte on a notify pipe per state wakes the
  station's reader; end of file on it means the process is gone.
- **The e-stop** has its own path: a datagram (`EstopRequest`) on a Unix socket in the
  abstract namespace, named after the data folder (`estop_address`). Every sender (REST
  and UI threads, `emma estop` in a shell) writes one datagram, atomically, and takes no
  lock; the tick drains the socket first thing, without blocking, and latches. A sender
  that bound an address of its own gets an `EstopAck` once the stop is latched.
- **The station's heartbeat** is a counter in the shared memory's header that the station
  bumps every `HEARTBEAT_PERIOD_S`; the tick watches it (`link_timeout_s`).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.drive.config import DriveConfig
from emma.arm.model import Model
from emma.control.controller import ControllerSettings

COMMANDS = frozenset(
    {
        "set_mode",
        "set_target",
        "set_joint_targets",
        "jog",
        "servo",
        "set_speed_scale",
        "reset",
        "start_sweep",
        "pause_task",
        "resume_task",
        "cancel_task",
        "claim_operator",
        "release_operator",
        "operator_heartbeat",
        "operator_disconnected",
    }
)
"""The `emma.control.controller.Controller` methods a `Call` may name (the e-stop is not one)."""
CANCELLABLE = frozenset({"set_target", "start_sweep"})
"""Commands that plan before they take effect: a `Cancel` can still stop them then."""

HEARTBEAT_PERIOD_S = 0.1
"""How often the station bumps its heartbeat counter."""

ESTOP_DATAGRAM_MAX = 1024
"""Largest e-stop datagram (bytes); longer reasons are cut."""


@dataclass(frozen=True)
class ControllerConfig:
    """What a controller process is started with.

    model: the robot and tank. table_path: the active table's file (loaded and checked
    again by the controller; None: no table fits the world, robotic targets are refused
    saying `why_no_table`). rate_hz, settings: the loop's. initial_q: (20,) rad where
    the arm is (None: home). estop_reason: start latched (a restart after a loss).
    estop_address: the e-stop socket's name. drive: the drives (`app.drive.config`).
    ring_memory: the flight recorder's ring (`StateBoard.create_ring().memory`), where the
    tick publishes every state too, or None (no recorder). plan_delay_s: an artificial
    delay of every plan (tests and benchmarks only: shows that a slow plan holds up
    nothing).
    """

    model: Model
    table_path: Path | None
    rate_hz: float
    settings: ControllerSettings
    estop_address: bytes
    initial_q: tuple[float, ...] | None = None
    estop_reason: str | None = None
    plan_delay_s: float = 0.0
    why_no_table: str | None = None
    drive: DriveConfig = field(default_factory=DriveConfig)
    ring_memory: Any = None


@dataclass(frozen=True)
class Call:
    """Run `Controller.<method>(*args, **kwargs)`; answer with a `Reply` if `reply`."""

    id: int
    method: str
    args: tuple[Any, ...] = ()
    kwargs: dict[str, Any] = field(default_factory=dict)
    reply: bool = True


@dataclass(frozen=True)
class Cancel:
    """The station stopped waiting for call `id`: if it has not taken effect yet, it must
    not (its reply then says it was cancelled). Read at once, even while a call runs."""

    id: int


@dataclass(frozen=True)
class SetTable:
    """Load the table at `path` (checksum and model hash checked) and use it for IK."""

    id: int
    path: Path


@dataclass(frozen=True)
class SetWorld:
    """Run `model` (other tank contents) with the table at `table_path` (loaded and checked
    for that world), or with none (robotic targets refused, saying `why_none`)."""

    id: int
    model: Model
    table_path: Path | None
    why_none: str | None = None


@dataclass(frozen=True)
class Inspect:
    """Ask for the process's own figures (`Report`)."""

    id: int


@dataclass(frozen=True)
class Timing:
    """Ask for the recent ticks' periods and computing times after `since_tick`
    (`emma.control.controller.TickTiming`)."""

    id: int
    since_tick: int = 0


@dataclass(frozen=True)
class Shutdown:
    """Bring the arm to rest (the e-stop if a browser holds control), then exit."""

    id: int


@dataclass(frozen=True)
class Reply:
    """The answer to a message `id`: `value`, or `error` (an `EmmaError`, re-raised by the
    station). tick: the controller's tick when it was served (the command holds from the
    next state on); operator: who holds control after it."""

    id: int
    value: Any
    error: BaseException | None
    tick: int
    operator: str | None


@dataclass(frozen=True)
class Ready:
    """The process ticks: its kernels took `warm_up_s` to compile or load; `priority` is
    the tick thread's scheduling ("SCHED_FIFO 10", "nice -10", "normal ...")."""

    pid: int
    warm_up_s: float
    specializations: int
    priority: str


@dataclass(frozen=True)
class Failed:
    """The process could not start (a table it cannot load, a bad setting): why."""

    error: str


@dataclass(frozen=True)
class Report:
    """The process's figures: its pid, kernels compiled after `Ready` (0 when the warm-up
    covered every command), and which web frameworks it has imported (none: the loop
    shares nothing with the web tier)."""

    pid: int
    specializations_after_ready: int
    web_modules: tuple[str, ...]


# ---------------------------------------------------------------------- the e-stop path


def estop_address(data: Path) -> bytes:
    """The abstract Unix socket name of the controller that serves data folder `data`."""
    digest = hashlib.sha256(str(Path(data).resolve()).encode()).hexdigest()[:24]
    return f"\0emma-estop-{digest}".encode()


@dataclass(frozen=True)
class EstopRequest:
    """One e-stop: why, and who asked (a browser id, "REST API", a user)."""

    reason: str
    by: str | None = None

    def encode(self) -> bytes:
        data = json.dumps({"reason": self.reason, "by": self.by}).encode()
        return data[:ESTOP_DATAGRAM_MAX]

    @classmethod
    def decode(cls, data: bytes) -> EstopRequest:
        """Anything that arrives is an e-stop: a datagram that is not ours still stops."""
        try:
            fields = json.loads(data.decode())
            return cls(
                str(fields["reason"])[:200],
                None if fields["by"] is None else str(fields["by"])[:100],
            )
        except (ValueError, KeyError, TypeError, AttributeError):
            return cls("unreadable e-stop datagram")


@dataclass(frozen=True)
class EstopAck:
    """Sent back to an e-stop sender that bound an address: the tick that latched it."""

    tick: int
    time_s: float
    pid: int = field(default_factory=os.getpid)

    def encode(self) -> bytes:
        return json.dumps({"tick": self.tick, "time_s": self.time_s, "pid": self.pid}).encode()

    @classmethod
    def decode(cls, data: bytes) -> EstopAck:
        fields = json.loads(data.decode())
        return cls(int(fields["tick"]), float(fields["time_s"]), int(fields["pid"]))


__all__ = [
    "COMMANDS",
    "ESTOP_DATAGRAM_MAX",
    "HEARTBEAT_PERIOD_S",
    "Call",
    "ControllerConfig",
    "EstopAck",
    "EstopRequest",
    "Failed",
    "Inspect",
    "Ready",
    "Reply",
    "Report",
    "SetTable",
    "SetWorld",
    "Shutdown",
    "Timing",
    "estop_address",
]
