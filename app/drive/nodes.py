"""The drive controller's OPC UA address space: one table that the simulator builds and the
station reads, and that docs/drive-link.md prints for a PLC programmer.

Every node has a string NodeId in the namespace `NAMESPACE` (`ns=<its index>;s=<id>`), a
browse name (the id's last part), a data type and a description. Two blocks are exchanged
every tick, each in one service call: the station writes `EmmaArm.Setpoints` (the sequence
number last) and reads `EmmaArm.Feedback`. `EmmaArm.Joints.<joint>` holds each joint's
values as analog items with engineering units and range (refreshed at 10 Hz, for an HMI or
a person browsing). `EmmaArm.Simulation` exists only in `emma drive-sim`: its fault
injection methods.

Angles are in degrees and velocities in degrees per second on the wire (UNECE codes DD
and E96); the station converts.
"""

from __future__ import annotations

from dataclasses import dataclass

from emma.arm.spec import JOINT_NAMES

NAMESPACE = "urn:emma:drive-controller"
"""The namespace URI of every node below."""

ROOT = "EmmaArm"


@dataclass(frozen=True)
class NodeSpec:
    """One variable: its id (a dotted path), data type, array or scalar, who writes it."""

    id: str
    type: str  # "Double", "UInt32", "UInt16", "Boolean", "String"
    array: bool
    writer: str  # "station" or "drive controller"
    unit: str  # "deg", "deg/s", "s", "ms" or ""
    description: str

    @property
    def name(self) -> str:
        return self.id.rsplit(".", 1)[-1]


def _n(id: str, type: str, writer: str, unit: str, description: str, *, array: bool = False):
    return NodeSpec(f"{ROOT}.{id}", type, array, writer, unit, description)


SETPOINTS: tuple[NodeSpec, ...] = (
    _n("Setpoints.Angles", "Double", "station", "deg",
       "The 20 commanded joint angles, in the station's joint order.", array=True),
    _n("Setpoints.Velocities", "Double", "station", "deg/s",
       "The 20 commanded joint velocities (feed-forward).", array=True),
    _n("Setpoints.Enable", "Boolean", "station", "",
       "Drives on. False: every joint ramps to a stop and holds on its brake. A stop "
       "(watchdog, e-stop, fault) is left only when Enable rises again."),
    _n("Setpoints.EStop", "Boolean", "station", "",
       "The e-stop: every joint ramps to a stop and holds on its brake."),
    _n("Setpoints.Sequence", "UInt32", "station", "",
       "One more each tick (wraps at 2^32); written last in the same Write as the rest, "
       "it makes the block a new setpoint."),
)  # fmt: skip
"""The block the station writes every tick, in one Write service call (this order)."""

FEEDBACK: tuple[NodeSpec, ...] = (
    _n("Feedback.Angles", "Double", "drive controller", "deg",
       "The 20 measured joint angles (encoders).", array=True),
    _n("Feedback.Velocities", "Double", "drive controller", "deg/s",
       "The 20 measured joint velocities.", array=True),
    _n("Feedback.Status", "UInt16", "drive controller", "",
       "Each drive's status word: 0x01 enabled, 0x02 moving, 0x04 brake engaged, 0x08 "
       "faulted, 0x10 stopping by itself, 0x20 e-stop.", array=True),
    _n("Feedback.FaultCode", "UInt16", "drive controller", "",
       "Each drive's fault word: 0 none, 1 drive fault, 2 over-torque (jammed), 3 enabled "
       "with a setpoint far from the measured angle.", array=True),
    _n("Feedback.Counter", "UInt32", "drive controller", "",
       "The drive controller's heartbeat: its cycle counter, advancing at least every "
       "10 ms. The station declares the link lost when it stops."),
    _n("Feedback.Clock", "Double", "drive controller", "s",
       "The drive controller's own clock since it started."),
    _n("Feedback.SequenceEcho", "UInt32", "drive controller", "",
       "The Sequence of the last setpoint applied."),
    _n("Feedback.SequenceGaps", "UInt32", "drive controller", "",
       "Setpoints found missing in the sequence since the drive controller started."),
    _n("Feedback.Enabled", "Boolean", "drive controller", "",
       "The drives follow their setpoints."),
    _n("Feedback.Brakes", "Boolean", "drive controller", "",
       "A holding brake is engaged."),
    _n("Feedback.StoppedWhy", "String", "drive controller", "",
       "Why the drive controller stopped the arm by itself (its watchdog), or empty."),
)  # fmt: skip
"""The block the station reads every tick, in one Read service call (this order)."""


def joint_nodes(joint: str) -> tuple[NodeSpec, ...]:
    """One joint's analog items (read-only, refreshed at 10 Hz)."""
    return (
        _n(f"Joints.{joint}.Setpoint", "Double", "drive controller", "deg",
           f"{joint}: the commanded angle (a copy of Setpoints.Angles)."),
        _n(f"Joints.{joint}.Measured", "Double", "drive controller", "deg",
           f"{joint}: the measured angle (a copy of Feedback.Angles)."),
        _n(f"Joints.{joint}.Status", "UInt16", "drive controller", "",
           f"{joint}: the drive's status word."),
        _n(f"Joints.{joint}.FaultCode", "UInt16", "drive controller", "",
           f"{joint}: the drive's fault word."),
    )  # fmt: skip


JOINTS: tuple[tuple[str, tuple[NodeSpec, ...]], ...] = tuple(
    (joint, joint_nodes(joint)) for joint in JOINT_NAMES
)

SIMULATION_STATE: tuple[NodeSpec, ...] = (
    _n("Simulation.EStopSeenAt", "Double", "drive controller", "s",
       "When the simulator first saw Setpoints.EStop set (CLOCK_MONOTONIC of its machine), "
       "or 0: for measuring the e-stop's way to the drives."),
    _n("Simulation.WatchdogMs", "Double", "drive controller", "ms",
       "The simulator's watchdog: no fresh setpoint for this long stops the arm."),
)  # fmt: skip

METHODS: tuple[tuple[str, str, tuple[tuple[str, str], ...]], ...] = (
    ("InjectDriveFault", "One drive reports a fault (Code, default 1) until Release.",
     (("Joint", "String"), ("Code", "UInt16"))),
    ("FreezeEncoder", "One joint's encoder stops counting (the drive does not know).",
     (("Joint", "String"),)),
    ("Jam", "One joint cannot move; it faults over-torque once driven for 0.25 s.",
     (("Joint", "String"),)),
    ("Release", "Every injected fault taken back (a drive fault clears on the next enable).",
     ()),
    ("StallLink", "Stop answering the station for Milliseconds (the drives keep control).",
     (("Milliseconds", "UInt32"),)),
    ("Restart", "The drive controller restarts: connections dropped, counter and sequence "
     "from zero, drives disabled; the arm stays where it is.", ()),
)  # fmt: skip
"""`EmmaArm.Simulation`'s methods: (name, description, input arguments)."""

UNITS: dict[str, tuple[str, int, str]] = {
    "deg": ("°", 17476, "degree [unit of angle]"),  # UNECE DD
    "deg/s": ("°/s", 4536630, "degree per second"),  # UNECE E96
    "s": ("s", 5457219, "second [unit of time]"),  # UNECE SEC
    "ms": ("ms", 4403766, "millisecond"),  # UNECE C26
}
"""Engineering units: display name, UNECE unit id, description."""

UNITS_NAMESPACE = "http://www.opcfoundation.org/UA/units/un/cefact"


def browse_table() -> str:
    """The address space as a Markdown table (docs/drive-link.md)."""
    rows = ["| NodeId (`ns=<urn:emma:drive-controller>;s=...`) | type | written by | unit | "
            "what it is |", "| --- | --- | --- | --- | --- |"]  # fmt: skip
    every = [*SETPOINTS, *FEEDBACK, *joint_nodes("<joint>"), *SIMULATION_STATE]
    for node in every:
        kind = f"{node.type}[20]" if node.array else node.type
        rows.append(f"| `{node.id}` | {kind} | {node.writer} | {node.unit} | {node.description} |")
    return "\n".join(rows)
