"""What a recording carries, channel by channel, and each published state's messages.

- `/emma/state` (JSON): the whole `ControllerState`, exactly (`app.recorder.codec`); what
  replay reads back and Foxglove's Raw Messages and Plot panels show.
- `/emma/joints/measured`, `/emma/joints/commanded` (`foxglove.JointStates`): the 20
  joints' angles (rad) and velocities (rad/s), by name, for Foxglove's plots.
- `/emma/log` (`foxglove.Log`): a stop, its reasons, a fault, a refused command and the
  e-stop's latch and reset, when they change.

The schemas are foxglove-sdk's own (their protobuf descriptors), so Foxglove decodes the
well-known ones without set-up.
"""

from __future__ import annotations

import json

from foxglove import messages as fox

from app.recorder.codec import state_json
from app.recorder.files import Channel
from emma.arm.spec import JOINT_NAMES
from emma.control.state import ControllerState

STATE = "/emma/state"
MEASURED = "/emma/joints/measured"
COMMANDED = "/emma/joints/commanded"
LOG = "/emma/log"

_STATE_SCHEMA = {
    "title": "emma.ControllerState",
    "description": "A state the controller published (every tick): app.recorder.codec.",
    "type": "object",
    "properties": {"tick": {"type": "integer"}, "time_s": {"type": "number"}},
}


def _fox(topic: str, message: type) -> Channel:
    schema = message.get_schema()  # type: ignore[attr-defined]
    return Channel(topic, schema.encoding, schema.name, schema.encoding, bytes(schema.data))


CHANNELS: tuple[Channel, ...] = (
    Channel(STATE, "json", "emma.ControllerState", "jsonschema",
            json.dumps(_STATE_SCHEMA).encode()),
    _fox(MEASURED, fox.JointStates),
    _fox(COMMANDED, fox.JointStates),
    _fox(LOG, fox.Log),
)  # fmt: skip


def state_messages(
    state: ControllerState, previous: ControllerState | None, wall_s: float
) -> list[tuple[str, bytes]]:
    """The messages of `state` (published at `wall_s`, seconds since the epoch), after
    `previous` (None: the first of a recording)."""
    stamp = fox.Timestamp.from_epoch_secs(wall_s)
    out = [
        (STATE, state_json(state).encode()),
        (MEASURED, _joints(stamp, state.q_measured, state.dq_measured)),
        (COMMANDED, _joints(stamp, state.q_commanded, state.dq_commanded)),
    ]
    out.extend((LOG, _log(stamp, level, text)) for level, text in events(state, previous))
    return out


def events(
    state: ControllerState, previous: ControllerState | None
) -> list[tuple[fox.LogLevel, str]]:
    """What changed that an operator reads in the log: stops, faults, refusals, e-stop."""
    out: list[tuple[fox.LogLevel, str]] = []
    before = previous
    if state.estopped and (before is None or not before.estopped):
        out.append((fox.LogLevel.Error, "E-STOP latched"))
    elif before is not None and before.estopped and not state.estopped:
        out.append((fox.LogLevel.Info, "e-stop reset"))
    if state.fault is not None and (before is None or before.fault != state.fault):
        out.append((fox.LogLevel.Error, f"fault: {state.fault}"))
    elif before is not None and before.fault is not None and state.fault is None:
        out.append((fox.LogLevel.Info, "fault cleared"))
    new = [r for r in state.stop_reasons if before is None or r not in before.stop_reasons]
    out.extend((fox.LogLevel.Warning, f"stop: {reason}") for reason in new)
    if state.rejected is not None and (before is None or before.rejected != state.rejected):
        out.append((fox.LogLevel.Warning, f"refused: {state.rejected}"))
    if before is not None and before.mode != state.mode:
        out.append((fox.LogLevel.Info, f"mode {state.mode}"))
    return out


def _joints(stamp: fox.Timestamp, q: object, dq: object) -> bytes:
    joints = [
        fox.JointState(name=name, position=float(a), velocity=float(v))
        for name, a, v in zip(JOINT_NAMES, q, dq, strict=True)  # type: ignore[call-overload]
    ]
    return bytes(fox.JointStates(timestamp=stamp, joints=joints).encode())


def _log(stamp: fox.Timestamp, level: fox.LogLevel, text: str) -> bytes:
    return bytes(fox.Log(timestamp=stamp, level=level, message=text, name="emma").encode())


__all__ = ["CHANNELS", "COMMANDED", "LOG", "MEASURED", "STATE", "events", "state_messages"]
