"""What goes to the arm's drives and what comes back, every tick.

The controller knows the arm only through a `Drive`: each tick it hands over a `Setpoint`
(the 20 commanded angles and velocities, the enable and e-stop flags, a sequence number)
and gets the newest `Feedback` (measured angles and velocities, each drive's status and
fault word, the drive controller's own counter and clock, brakes and enable), or None when
no feedback has come yet. Two kinds: `sim` (`emma.drive.sim.SimDrive`, today's plant in
process) and `opcua` (`app.drive.client.OpcUaDrive`, the drive controller over OPC UA).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class Status(enum.IntFlag):
    """Bits of a drive's status word (one per joint, UInt16 on the wire)."""

    ENABLED = 0x01
    """The drive follows its setpoint (power on, brake released)."""
    MOVING = 0x02
    """The joint moves (its speed is above the standstill threshold)."""
    BRAKE = 0x04
    """The holding brake is engaged."""
    FAULT = 0x08
    """The drive is faulted (its fault code says why): it holds the joint on its brake."""
    STOPPING = 0x10
    """The drive controller ramps the joint to a stop by itself (watchdog, e-stop, fault)."""
    ESTOP = 0x20
    """The e-stop flag of the setpoints is set."""


class FaultCode(enum.IntEnum):
    """A drive's fault word (UInt16 on the wire); 0 is no fault."""

    NONE = 0
    DRIVE = 1
    """The drive reports an internal fault (power stage, over-temperature, ...)."""
    OVER_TORQUE = 2
    """The joint does not follow its command under full torque: jammed."""
    ENABLE_FAR = 3
    """Enabled with a setpoint far from the measured angle: refused, so as not to jump."""

    def describe(self) -> str:
        return _FAULT_TEXT[self]


_FAULT_TEXT = {
    FaultCode.NONE: "no fault",
    FaultCode.DRIVE: "drive fault (the drive reports an internal fault)",
    FaultCode.OVER_TORQUE: "over-torque (the joint does not follow under full torque: jammed)",
    FaultCode.ENABLE_FAR: "enabled with a setpoint far from the measured angle",
}


def describe_fault(code: int) -> str:
    """A fault word in words (unknown codes say their number)."""
    try:
        return FaultCode(code).describe()
    except ValueError:
        return f"fault code {code} (unknown to the station)"


@dataclass(frozen=True)
class Setpoint:
    """One tick's command to the drives."""

    seq: int
    """Sequence number: one more each tick (UInt32, wraps)."""
    q: np.ndarray
    """The 20 commanded angles (rad)."""
    dq: np.ndarray
    """The 20 commanded velocities (rad/s), the drives' feed-forward."""
    enable: bool
    """Drives on; off: every joint ramps to a stop and holds on its brake."""
    estop: bool
    """The e-stop: every joint ramps to a stop and holds on its brake, until it is clear."""


@dataclass(frozen=True)
class Feedback:
    """The drive controller's newest report."""

    q: np.ndarray
    """The 20 measured angles (rad), at the encoders' resolution."""
    dq: np.ndarray
    """The 20 measured velocities (rad/s)."""
    status: np.ndarray
    """Each drive's status word `(20,)` (`Status` bits)."""
    fault: np.ndarray
    """Each drive's fault word `(20,)` (`FaultCode`, 0 is none)."""
    counter: int
    """The drive controller's cycle counter: it advances whenever the report is fresh."""
    clock_s: float
    """The drive controller's own clock (s)."""
    seq_echo: int
    """The sequence number of the last setpoint the drive controller applied."""
    gaps: int
    """Setpoints the drive controller found missing in the sequence, since it started."""
    enabled: bool
    """The drives are enabled."""
    brakes: bool
    """Any brake is engaged."""
    stopped_why: str
    """Why the drive controller stopped the arm by itself ("" when it did not)."""
    round_trip_s: float | None = None
    """Setpoint to the feedback that acknowledges it (s), as the link measured it."""


class Drive(Protocol):
    """What the controller needs of the arm's drives (`sim` or `opcua`)."""

    kind: str
    """"sim" or "opcua"."""

    def reset(self, q: np.ndarray) -> None:
        """Place the arm at `q` `(20,)` (rad), at rest (a simulation only; a real drive
        ignores it: its angles are what they are)."""
        ...

    def exchange(self, setpoint: Setpoint, dt: float) -> Feedback | None:
        """Send this tick's setpoint (never waits for the network); return the newest
        feedback, or None when none has come yet."""
        ...

    def link(self) -> str | None:
        """None while the link is up; otherwise why it is down."""
        ...

    def close(self) -> None:
        """Let go of the link (nothing for `sim`)."""
        ...
