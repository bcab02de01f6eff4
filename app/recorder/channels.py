"""What a recording carries, channel by channel, and each published state's messages.

- `/emma/state` (JSON): the whole `ControllerState`, exactly (`app.recorder.codec`); what
  replay reads back and Foxglove's Raw Messages and Plot panels show.
- `/emma/joints/measured`, `/emma/joints/commanded` (`foxglove.JointStates`): the 20
  joints' angles (rad) and velocities (rad/s), by name, for Foxglove's plots.
- `/emma/log` (`foxglove.Log`): a stop, its reasons, a fault, a refused command and the
  e-stop's latch and reset, when they change.
- `/tf` (`foxglove.FrameTransforms`): every link's pose and the TCP's, every state
  (`app.recorder.scene`).
- `/emma/scene` (`foxglove.SceneUpdate`): the arm's bodies in their frames, the tank and
  its contents; as each file starts and when the world changes.
- `/emma/world` (JSON): the world the station runs (its name, revision, hash and its
  self-contained world file), when each file starts and when it changes: what replay
  draws the scene from.
- `/emma/audit` (JSON): each audit record as stored (`app.access.audit`): who commanded
  what, from where, and its outcome, linked to its request by `params.request`.

The schemas are foxglove-sdk's own (their protobuf descriptors), so Foxglove decodes the
well-known ones without set-up.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict

from foxglove import messages as fox

from app.access.audit import AuditRecord
from app.recorder.codec import state_json
from app.recorder.files import Channel
from app.recorder.scene import frame_transforms, scene_update
from emma.arm.model import Model
from emma.arm.spec import JOINT_NAMES
from emma.control.state import ControllerState
from emma.world.file import World

STATE = "/emma/state"
MEASURED = "/emma/joints/measured"
COMMANDED = "/emma/joints/commanded"
LOG = "/emma/log"
TF = "/tf"
SCENE = "/emma/scene"
WORLD = "/emma/world"
AUDIT = "/emma/audit"

_STATE_SCHEMA = {
    "title": "emma.ControllerState",
    "description": "A state the controller published (every tick): app.recorder.codec.",
    "type": "object",
    "properties": {"tick": {"type": "integer"}, "time_s": {"type": "number"}},
}
_WORLD_SCHEMA = {
    "title": "emma.World",
    "description": "The world the station runs: emma.world.file's self-contained TOML.",
    "type": "object",
    "properties": {
        "name": {"type": "string"},
        "revision": {"type": "integer"},
        "hash": {"type": "string"},
        "toml": {"type": "string"},
    },
}
_AUDIT_SCHEMA = {
    "title": "emma.AuditRecord",
    "description": "One record of the station's audit trail, as stored: app.access.audit.",
    "type": "object",
    "properties": {
        "seq": {"type": "integer"},
        "at": {"type": "string"},
        "user": {"type": ["string", "null"]},
        "kind": {"type": "string"},
        "outcome": {"type": "string"},
    },
}


def _fox(topic: str, message: type) -> Channel:
    schema = message.get_schema()  # type: ignore[attr-defined]
    return Channel(topic, schema.encoding, schema.name, schema.encoding, bytes(schema.data))


def _json(topic: str, schema: Mapping[str, object]) -> Channel:
    return Channel(topic, "json", str(schema["title"]), "jsonschema", json.dumps(schema).encode())


CHANNELS: tuple[Channel, ...] = (
    _json(STATE, _STATE_SCHEMA),
    _fox(MEASURED, fox.JointStates),
    _fox(COMMANDED, fox.JointStates),
    _fox(LOG, fox.Log),
    _fox(TF, fox.FrameTransforms),
    _fox(SCENE, fox.SceneUpdate),
    _json(WORLD, _WORLD_SCHEMA),
    _json(AUDIT, _AUDIT_SCHEMA),
)


def state_messages(
    model: Model, state: ControllerState, previous: ControllerState | None, wall_s: float
) -> list[tuple[str, bytes]]:
    """The messages of `state` (published at `wall_s`, seconds since the epoch) of the arm
    of `model`, after `previous` (None: the first of a recording)."""
    stamp = fox.Timestamp.from_epoch_secs(wall_s)
    out = [
        (STATE, state_json(state).encode()),
        (MEASURED, _joints(stamp, state.q_measured, state.dq_measured)),
        (COMMANDED, _joints(stamp, state.q_commanded, state.dq_commanded)),
        (TF, bytes(frame_transforms(model, state.q_measured, stamp).encode())),
    ]
    out.extend((LOG, log_message(wall_s, level, text)) for level, text in events(state, previous))
    return out


def world_messages(model: Model, world: World, wall_s: float) -> list[tuple[str, bytes]]:
    """The messages that say which world the station runs (`model`: the arm in its tank
    holding `world`'s contents), at `wall_s`."""
    stamp = fox.Timestamp.from_epoch_secs(wall_s)
    about = {
        "name": world.name,
        "revision": world.revision,
        "hash": world.hash,
        "toml": world.to_toml(self_contained=True),
    }
    return [
        (WORLD, json.dumps(about).encode()),
        (SCENE, bytes(scene_update(model.arm, model.tank, stamp).encode())),
    ]


def audit_message(record: AuditRecord) -> bytes:
    """An audit record as its channel carries it."""
    return json.dumps(asdict(record), default=str).encode()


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


def log_message(wall_s: float, level: fox.LogLevel, text: str) -> bytes:
    """A `foxglove.Log` message at `wall_s` (seconds since the epoch)."""
    stamp = fox.Timestamp.from_epoch_secs(wall_s)
    return bytes(fox.Log(timestamp=stamp, level=level, message=text, name="emma").encode())


__all__ = [
    "AUDIT",
    "CHANNELS",
    "COMMANDED",
    "LOG",
    "MEASURED",
    "SCENE",
    "STATE",
    "TF",
    "WORLD",
    "audit_message",
    "events",
    "log_message",
    "state_messages",
    "world_messages",
]
