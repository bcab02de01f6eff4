"""What Foxglove draws from a recording, and what it says besides the states: the link
frames match the arm's forward kinematics, the scene holds the arm, the tank and every
object of the world, the world and the audit records are in the file (each file whole in
itself), and the live server serves the same channels on loopback only."""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from foxglove import messages as fox
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from scipy.spatial.transform import Rotation

from app.access.audit import AuditReader, AuditTrail
from app.access.roles import local_admin
from app.control.board import StateBoard
from app.recorder.channels import AUDIT, CHANNELS, LOG, SCENE, STATE, TF, WORLD
from app.recorder.files import RecordingFiles, recordings
from app.recorder.process import Recorder, audit_time_ns, open_recorder
from app.recorder.read import messages
from app.recorder.scene import METRES_PER_FOOT, frame_transforms, scene_update
from app.settings import NotLoopbackError, Settings, check_loopback
from emma import default_model
from emma.arm.spec import LINK_NAMES
from emma.control.clock import FakeClock
from emma.control.controller import Controller
from emma.world.file import load_world

MODEL = default_model()
EXAMPLE = Path(__file__).parents[3] / "worlds" / "example-tank.toml"


def decode(name: str, data: bytes) -> Any:
    """A foxglove message from its bytes, decoded with the schema the recording carries
    (what Foxglove itself does): the schema's descriptors, not foxglove-sdk's classes."""
    schema = next(c for c in CHANNELS if c.schema_name == name)
    files = descriptor_pb2.FileDescriptorSet.FromString(schema.schema_data)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name)).FromString(data)


def test_the_link_frames_are_the_arms_forward_kinematics_in_metres() -> None:
    q = np.radians(np.linspace(-20.0, 25.0, 20))
    stamp = fox.Timestamp.from_epoch_secs(1.8e9)
    message = decode("foxglove.FrameTransforms", frame_transforms(MODEL, q, stamp).encode())
    frames = [*MODEL.link_frames(q), MODEL.tcp_frame(q)]
    assert [t.child_frame_id for t in message.transforms] == [*LINK_NAMES, "tcp"]
    for transform, frame in zip(message.transforms, frames, strict=True):
        assert transform.parent_frame_id == "world" and transform.timestamp.seconds == 1_800_000_000
        p = transform.translation
        assert np.allclose([p.x, p.y, p.z], frame[:3, 3] * METRES_PER_FOOT, atol=1e-9)
        r = transform.rotation
        turn = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
        assert np.allclose(turn, frame[:3, :3], atol=1e-9)


def test_the_scene_holds_the_arm_the_tank_and_every_object_of_the_world() -> None:
    world = load_world(EXAMPLE)
    model = world.model(MODEL)
    stamp = fox.Timestamp.from_epoch_secs(1.0)
    scene = decode("foxglove.SceneUpdate", scene_update(model.arm, model.tank, stamp).encode())
    assert len(scene.deletions) == 1  # everything before goes: a removed object too
    by_id = {e.id: e for e in scene.entities}
    objects = {f"object/{o.name}" for o in world.objects}
    assert set(by_id) == {*LINK_NAMES, "tank", *objects} | ({"waste"} if world.waste else set())
    for name in LINK_NAMES:  # each body drawn in its link's frame, moving with it
        assert by_id[name].frame_id == name and by_id[name].triangles[0].indices
    tank = by_id["tank"]
    assert tank.frame_id == "world" and len(tank.triangles) == 3 and tank.lines
    wall_top = max(p.z for p in tank.triangles[0].points)
    assert math.isclose(wall_top, model.tank.wall_height_ft * METRES_PER_FOOT, rel_tol=1e-6)
    for obstacle in world.objects:
        points = by_id[f"object/{obstacle.name}"].triangles[0].points
        centre = np.mean([[p.x, p.y, p.z] for p in points], axis=0) / METRES_PER_FOOT
        assert np.all(np.isfinite(centre))
    if world.waste is not None:
        assert len(by_id["waste"].triangles[0].colors) == len(by_id["waste"].triangles[0].points)


def _ring_and_controller() -> tuple[StateBoard, Controller]:
    return StateBoard.create_ring(), Controller(MODEL, None, clock=FakeClock())


def _publish(ring: StateBoard, controller: Controller, ticks: int) -> None:
    for _ in range(ticks):
        ring.publish(pickle.dumps(controller.run_ticks(1), protocol=pickle.HIGHEST_PROTOCOL))


def test_every_file_opens_with_the_world_and_what_holds_then(tmp_path: Path) -> None:
    world = load_world(EXAMPLE)
    ring, controller = _ring_and_controller()
    now = [0.0]
    recorder = open_recorder(
        ring, MODEL, 1.8e9, tmp_path, max_bytes=10**10, file_bytes=10**9, file_seconds=60.0,
        clock=lambda: now[0],
    )  # fmt: skip
    files = recorder.files
    assert files is not None
    recorder.set_world(world)
    _publish(ring, controller, 3)
    recorder.poll()
    controller.estop("the test's e-stop")
    _publish(ring, controller, 3)
    recorder.poll()
    now[0] = 61.0  # the next state starts a new file
    _publish(ring, controller, 3)
    recorder.poll()
    files.close()
    first, second = recordings(tmp_path)
    for path, count in ((first, 6), (second, 3)):
        topics = [topic for topic, _, _ in messages(path)]
        assert topics[:2] == [WORLD, SCENE] and topics.count(WORLD) == 1
        recorded = json.loads(next(d for t, _, d in messages(path) if t == WORLD))
        assert (recorded["name"], recorded["hash"]) == (world.name, world.hash)
        again = tmp_path / "again.toml"
        again.write_text(recorded["toml"])
        assert load_world(again).hash == world.hash
        assert topics.count(TF) == topics.count(STATE) == count
    # The second file says again that the e-stop holds, before its first state.
    second_file = [(t, d) for t, _, d in messages(second)]
    first_state = [t for t, _ in second_file].index(STATE)
    before = b"".join(d for t, d in second_file[:first_state] if t == LOG)
    assert b"E-STOP latched" in before


def test_the_audit_records_are_recorded_with_their_time_and_in_order(tmp_path: Path) -> None:
    trail = AuditTrail(tmp_path / "data")
    trail.append("mode", local_admin(), "cli", {"mode": "teleop"})  # before: not recorded
    ring, controller = _ring_and_controller()
    files = RecordingFiles(
        tmp_path / "rec", CHANNELS, max_bytes=10**10, file_bytes=10**9, file_seconds=60.0
    )
    reader = AuditReader(tmp_path / "data")
    recorder = Recorder(ring, MODEL, 1.8e9, files=files, audit=reader)
    seqs = [
        trail.append("target", local_admin(), "rest", {"request": "r-1", "x_ft": 10.0}),
        trail.append(
            "mode", local_admin(), "ui", {"mode": "robotic"}, outcome="refused", reason="estop"
        ),
    ]
    _publish(ring, controller, 2)
    recorder.poll()
    assert recorder.poll_audit() == 2 and recorder.poll_audit() == 0
    trail.close()
    reader.close()
    files.close()
    (path,) = recordings(tmp_path / "rec")
    got = [(at, json.loads(d)) for t, at, d in messages(path) if t == AUDIT]
    assert [r["seq"] for _, r in got] == seqs
    assert got[0][1]["params"]["request"] == "r-1" and got[1][1]["outcome"] == "refused"
    for at, record in got:
        assert abs(at / 1e9 - _epoch(record["at"])) < 1e-6
        assert at == audit_time_ns(_as_record(record))


def _epoch(text: str) -> float:
    from datetime import datetime

    return datetime.fromisoformat(text).timestamp()


def _as_record(fields: dict[str, Any]) -> Any:
    from app.access.audit import AuditRecord

    return AuditRecord(**fields)


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.10", "::", "station.plant.example"])
def test_the_live_server_refuses_a_bind_that_is_not_loopback(host: str) -> None:
    with pytest.raises(NotLoopbackError, match=r"loopback only.*SSH tunnel"):
        check_loopback(host)
    with pytest.raises(ValueError, match="loopback only"):
        Settings(foxglove=f"[{host}]:8765" if ":" in host else f"{host}:8765")
    from app.recorder.live import LiveServer

    with pytest.raises(NotLoopbackError):
        LiveServer(CHANNELS, host, 0)


@pytest.mark.parametrize("text", ["8765", "127.0.0.1:8765", "localhost:0", "[::1]:9000"])
def test_a_loopback_live_bind_is_taken(text: str) -> None:
    bind = Settings(foxglove=text).foxglove_bind
    assert bind is not None and check_loopback(bind[0]) == bind[0]


@pytest.mark.parametrize("text", ["http", "127.0.0.1:99999", "127.0.0.1:"])
def test_a_bad_live_bind_says_what_is_allowed(text: str) -> None:
    with pytest.raises(ValueError, match=r"\[HOST:\]PORT"):
        Settings(foxglove=text)


def test_the_live_server_serves_the_recordings_channels_to_a_foxglove_client() -> None:
    """A client of Foxglove's WebSocket protocol sees every channel advertised with its
    schema, subscribes, and receives the states and, as a late joiner, the scene."""
    from websockets.sync.client import connect

    from app.recorder.live import LiveServer

    live = LiveServer(CHANNELS, "127.0.0.1", 0)
    ring, controller = _ring_and_controller()
    recorder = Recorder(ring, MODEL, 1.8e9, live=live)
    recorder.set_world(load_world(EXAMPLE))
    try:
        with connect(f"ws://127.0.0.1:{live.port}", subprotocols=["foxglove.sdk.v1"]) as socket:  # type: ignore[list-item]
            advertised: dict[str, Any] = {}
            while len(advertised) < len(CHANNELS):
                message = json.loads(socket.recv(timeout=10))
                if message.get("op") == "advertise":
                    advertised.update({c["topic"]: c for c in message["channels"]})
            assert {t: c["schemaName"] for t, c in advertised.items()} == {
                c.topic: c.schema_name for c in CHANNELS
            }
            wanted = {1: advertised[STATE]["id"], 2: advertised[SCENE]["id"]}
            subscriptions = [{"id": k, "channelId": v} for k, v in wanted.items()]
            socket.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            seen: dict[int, bytes] = {}
            for _ in range(200):
                _publish(ring, controller, 1)
                recorder.poll()
                try:
                    frame = socket.recv(timeout=0.05)
                except TimeoutError:
                    continue
                if isinstance(frame, bytes) and frame[0] == 1:  # a message's data
                    seen.setdefault(int.from_bytes(frame[1:5], "little"), frame[13:])
                if len(seen) == 2:
                    break
            assert json.loads(seen[1])["tick"] >= 1
            scene = decode("foxglove.SceneUpdate", seen[2])
            assert "tank" in {e.id for e in scene.entities}
    finally:
        live.close()


def test_the_docs_foxglove_layout_is_the_one_built_and_reads_only_recorded_channels() -> None:
    from app.recorder.layout import layout_json

    docs = Path(__file__).parents[3] / "docs" / "foxglove-layout.json"
    assert docs.read_text() == layout_json(), "run: python -m app.recorder.layout > " + str(docs)
    layout = json.loads(docs.read_text())
    text = json.dumps(layout)
    topics = {c.topic for c in CHANNELS}
    import re

    used = set(re.findall(r'"(/[a-z/_]+)', text)) | {
        m.split(".")[0] for m in re.findall(r'"(/[a-z/_]+\.[^"]*)"', text)
    }
    assert used and used <= topics, used - topics
    kinds = set(re.findall(r'"panelType": "(\w+)"', text))
    assert {"ThreeDee", "Plot", "Log"} <= kinds


def test_no_state_is_split_between_two_files(tmp_path: Path) -> None:
    ring, controller = _ring_and_controller()
    recorder = open_recorder(
        ring, MODEL, 1.8e9, tmp_path, max_bytes=10**10, file_bytes=9_000, file_seconds=60.0,
        chunk_bytes=2_000,
    )  # fmt: skip
    for _ in range(40):
        _publish(ring, controller, 1)
        recorder.poll()
    assert recorder.files is not None
    recorder.files.close()
    kept = recordings(tmp_path)
    assert len(kept) >= 3
    for path in kept:
        topics = [t for t, _, _ in messages(path) if t not in (WORLD, SCENE, LOG)]
        assert topics[0] == STATE and topics.count(STATE) == topics.count(TF)
        assert len(topics) == 4 * topics.count(STATE)  # state, two joint states, frames


def test_a_cut_opens_with_the_world_and_scene_in_force_at_its_start(tmp_path: Path) -> None:
    from app.recorder.read import cut

    world = load_world(EXAMPLE)
    ring, controller = _ring_and_controller()
    recorder = open_recorder(
        ring, MODEL, 1.8e9, tmp_path / "rec", max_bytes=10**10, file_bytes=10**9,
        file_seconds=60.0,
    )  # fmt: skip
    recorder.set_world(world)
    _publish(ring, controller, 100)
    recorder.poll()
    assert recorder.files is not None
    recorder.files.close()
    (path,) = recordings(tmp_path / "rec")
    times = [at for t, at, _ in messages(path) if t == STATE]
    since, until = times[50], times[60]
    assert cut([path], since, until, tmp_path / "cut.mcap") == 11 * 4 + 2
    got = list(messages(tmp_path / "cut.mcap"))
    assert [t for t, _, _ in got[:2]] == [WORLD, SCENE] and {at for _, at, _ in got[:2]} == {since}
    assert json.loads(got[0][2])["hash"] == world.hash
    assert all(since <= at <= until for _, at, _ in got)
