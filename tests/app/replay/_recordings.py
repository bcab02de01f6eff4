"""Recordings for the replay's tests, made as the station makes them: a `Controller` on a
`FakeClock`, its states published into a ring and written by the `Recorder`, the audit
trail's records read from a real store (`AuditTrail`, `AuditReader`)."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import pickle
import struct
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from app.access.audit import AuditReader, AuditTrail
from app.access.roles import Identity
from app.control.board import StateBoard
from app.recorder.channels import AUDIT, CHANNELS, LOG, STATE, audit_message, log_message
from app.recorder.codec import state_json
from app.recorder.files import RecordingFiles, recordings
from app.recorder.process import Recorder
from emma import default_model
from emma.control.clock import FakeClock
from emma.control.controller import Controller
from emma.control.state import ControllerState
from emma.world.file import load_world

MODEL = default_model()
EXAMPLE = Path(__file__).parents[3] / "worlds" / "example-tank.toml"
OPERATOR = Identity("ana", "operator", "session", "browser-1")


class Session(NamedTuple):
    """A recorded session: its file and every state published, in order."""

    path: Path
    published: list[ControllerState]
    world_names: tuple[str, ...]


def record_session(folder: Path) -> Session:
    """A short session: the example world, teleop with a move of stage 1 by 10 deg (each
    command an audit record before the controller runs it), the world edited (an object
    removed), an e-stop, a mode change refused under it; 80 states.

    States are logged at the wall time their fake clock says; the session waits for the
    wall clock to catch up before each audit record or world (stored at the real time), so
    that these fall between the states they came after, as in a station."""
    data = folder / "data"
    trail = AuditTrail(data)
    reader = AuditReader(data)
    ring = StateBoard.create_ring()
    files = RecordingFiles(
        folder / "recordings", CHANNELS, max_bytes=10**10, file_bytes=10**9, file_seconds=3600.0
    )
    clock = FakeClock()
    controller = Controller(MODEL, None, clock=clock)
    recorder = Recorder(ring, MODEL, time.time() - clock.now() + 0.05, files=files, audit=reader)
    files._on_new_file = recorder.on_new_file
    world = load_world(EXAMPLE)
    published: list[ControllerState] = []

    def run(ticks: int) -> None:
        for _ in range(ticks):
            state = controller.run_ticks(1)
            ring.publish(pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))
            published.append(state)
        recorder.poll()

    def catch_up() -> None:  # the wall clock passes the newest state's time
        while time.time() <= published[-1].time_s + recorder.wall_offset_s + 1e-3:
            time.sleep(0.005)

    def command(kind: str, params: dict[str, object], **outcome: object) -> None:
        catch_up()
        trail.append(kind, OPERATOR, "ui", params, **outcome)  # type: ignore[arg-type]
        recorder.poll_audit()
        clock.advance(max(0.0, time.time() - recorder.wall_offset_s - clock.now()))

    recorder.set_world(world)
    run(10)
    command("mode", {"mode": "teleop"})
    controller.set_mode("teleop")
    targets = np.array(controller.state.q11_commanded)
    targets[1] += math.radians(10.0)
    command("joints", {"stage1": float(targets[1])})
    controller.set_joint_targets(targets)
    run(30)
    catch_up()
    edited = world.without_object(world.objects[0].name)
    recorder.set_world(edited)
    run(10)
    command("estop", {})
    controller.estop("the operator's e-stop")
    run(10)
    command("mode", {"mode": "teleop"}, outcome="refused", reason="the e-stop is latched")
    with contextlib.suppress(Exception):  # refused under the e-stop
        controller.set_mode("teleop")
    run(20)
    files.close()
    trail.close()
    reader.close()
    (path,) = recordings(folder / "recordings")
    return Session(path, published, (world.name, edited.name))


def write_long_recording(
    path: Path, states: int, *, chunk_bytes: int = 64_000, every_event: int = 1000
) -> list[int]:
    """A recording of `states` states at 50 Hz (one real state, its tick, time and angles
    changed), with a stop line in the log and an audit record every `every_event` states;
    small chunks, so that the file has many. Returns the states' log times (ns)."""
    from foxglove import messages as fox

    from app.access.audit import AuditRecord

    base = Controller(MODEL, None, clock=FakeClock()).run_ticks(1)
    files = RecordingFiles(
        path.parent, CHANNELS, max_bytes=10**11, file_bytes=10**11, file_seconds=10**9,
        chunk_bytes=chunk_bytes,
    )  # fmt: skip
    start_s = 1.8e9
    times = []
    for k in range(states):
        q = np.array(base.q_measured)
        q[0] = math.sin(k / 500.0)
        state = dataclasses.replace(base, tick=k + 1, time_s=k * 0.02, q_measured=q)
        at = round((start_s + state.time_s) * 1e9)
        files.write(STATE, at, state_json(state).encode())
        times.append(at)
        if k % every_event == every_event // 2:
            files.write(LOG, at, log_message(at / 1e9, fox.LogLevel.Warning, f"stop: test {k}"))
            record = AuditRecord(
                k, "2027-01-15T08:00:00+00:00", "ana", "operator", "browser-1", "ui", "target",
                {"k": k}, "accepted", None, "", "",
            )  # fmt: skip
            files.write(AUDIT, at + 5_000_000, audit_message(record))
    written = files.path
    files.close()
    assert written is not None
    written.rename(path)
    return times


def assert_same(got: object, sent: object, where: str = "state") -> None:
    """`got` is `sent` to the bit: dataclasses field by field, arrays by their bytes and
    dtype, floats by their bits (NaN is NaN, -0.0 is not 0.0), the rest equal and of one
    type."""
    assert type(got) is type(sent), where
    if dataclasses.is_dataclass(sent) and not isinstance(sent, type):
        for field in dataclasses.fields(sent):
            assert_same(
                getattr(got, field.name), getattr(sent, field.name), f"{where}.{field.name}"
            )
    elif isinstance(sent, np.ndarray):
        assert isinstance(got, np.ndarray) and got.dtype == sent.dtype, where
        assert got.shape == sent.shape and got.tobytes() == sent.tobytes(), where
    elif isinstance(sent, (tuple, list)):
        assert isinstance(got, (tuple, list)) and len(got) == len(sent), where
        for k, (a, b) in enumerate(zip(got, sent, strict=True)):
            assert_same(a, b, f"{where}[{k}]")
    elif isinstance(sent, float):
        assert struct.pack("<d", got) == struct.pack("<d", sent), where
    else:
        assert got == sent, where
