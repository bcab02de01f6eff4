"""The station's replay processes (`app.replays`): one per (owner, recording), reused,
stopped once unused for a minute (on a fake clock), at most `limit` at once, a start that
fails said in its own words, a replay deaf to SIGTERM killed, and every one stopped when
the station closes; the real `emma replay` on a loopback port, below the web tier,
letting in only the connections that carry its key."""

from __future__ import annotations

import os
import sys
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import viser
import websockets.sync.client
from websockets.exceptions import ConnectionClosed

from app.errors import ReplayStartError, TooManyReplaysError
from app.replays import IDLE_S, REPLAY_NICE, ReplaySessions
from app.settings import Settings
from app.station import Station
from app.ui._connections import REPLAY_KEY_HEADER
from emma.control.clock import FakeClock

sys.path.insert(0, str(Path(__file__).resolve().parent / "replay"))
from _recordings import record_session  # the replay tests' own recordings

STAND_IN = r"""
import signal, sys, time
path, how = sys.argv[1], sys.argv[2]
if how == "fails":
    print("emma replay: " + path + ": no controller state on /emma/state", flush=True)
    sys.exit(2)
if how == "deaf":
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
print("(a banner with http://127.0.0.1:1/ in it)", flush=True)
print("REPLAY (not live) of " + path + ": 3 states, 0.1 s", flush=True)
print("  http://127.0.0.1:45678/   Ctrl-C to stop", flush=True)
if how == "ends":
    sys.exit(0)
time.sleep(60)
"""
"""Stands for `emma replay`: says its port as it does, then waits (or fails, or ignores
SIGTERM, or ends at once)."""


def _first_message(port: int, headers: dict[str, str]) -> bytes | str:
    with websockets.sync.client.connect(
        f"ws://127.0.0.1:{port}",
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        additional_headers=headers,
        open_timeout=10,
    ) as socket:
        return socket.recv(timeout=10)


def stand_in(how: str = "waits") -> Callable[[Path], list[str]]:
    return lambda path: [sys.executable, "-c", STAND_IN, str(path), how]


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def replays(clock: FakeClock) -> Iterator[ReplaySessions]:
    sessions = ReplaySessions(clock=clock.now, command=stand_in(), reap_period_s=None)
    yield sessions
    sessions.close()


def _recording(folder: Path, name: str = "emma-20270115T080000.000Z.mcap") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_bytes(b"")  # the stand-in never reads it
    return path


def test_a_replay_is_a_process_of_its_own_that_says_its_port(
    replays: ReplaySessions, tmp_path: Path
) -> None:
    replay = replays.open("session-a", _recording(tmp_path), user="ana")
    assert replay.port == 45678  # from the line after REPLAY, not the banner's
    assert replay.running and replay.process.pid != os.getpid()
    assert replays.running() == [replay]


def test_the_same_owner_and_recording_reuse_one_replay_and_others_get_their_own(
    replays: ReplaySessions, tmp_path: Path
) -> None:
    first, second = _recording(tmp_path), _recording(tmp_path, "emma-20270115T090000.000Z.mcap")
    replay = replays.open("session-a", first)
    assert replays.open("session-a", first) is replay
    others = {replays.open("session-b", first), replays.open("session-a", second)}
    assert replay not in others and len(others) == 2
    assert len({r.process.pid for r in replays.running()}) == 3


def test_an_unused_replay_stops_after_a_minute_and_one_in_use_does_not(
    replays: ReplaySessions, clock: FakeClock, tmp_path: Path
) -> None:
    idle = replays.open("session-a", _recording(tmp_path))
    used = replays.open("session-b", _recording(tmp_path))
    with replays.using(used):
        clock.advance(IDLE_S - 1.0)
        assert replays.reap() == []
        clock.advance(2.0)
        assert replays.reap() == [idle]  # its page never connected, or left a minute ago
        assert not idle.running and idle.process.returncode is not None
        clock.advance(10 * IDLE_S)
        assert replays.reap() == []  # a websocket uses it, however long
    clock.advance(IDLE_S - 1.0)
    assert replays.reap() == []  # a minute from its websocket's end, not from its start
    clock.advance(2.0)
    assert replays.reap() == [used] and not used.running
    assert replays.running() == []


def test_at_the_limit_another_replay_is_refused_until_one_stops(
    clock: FakeClock, tmp_path: Path
) -> None:
    replays = ReplaySessions(limit=2, clock=clock.now, command=stand_in(), reap_period_s=None)
    try:
        path = _recording(tmp_path)
        first = replays.open("session-a", path)
        second = replays.open("session-b", path)
        with pytest.raises(TooManyReplaysError) as refused:
            replays.open("session-c", path)
        assert "2 replays at once" in str(refused.value) and refused.value.status == 503
        clock.advance(IDLE_S / 2)
        assert replays.open("session-a", path) is first  # one running is still reused
        clock.advance(IDLE_S / 2 + 1.0)
        assert replays.reap() == [second]  # first was opened again half a minute later
        assert replays.open("session-c", path).running
    finally:
        replays.close()


def test_a_replay_that_does_not_start_says_why_in_its_own_words(
    clock: FakeClock, tmp_path: Path
) -> None:
    replays = ReplaySessions(clock=clock.now, command=stand_in("fails"), reap_period_s=None)
    path = _recording(tmp_path)
    with pytest.raises(ReplayStartError) as failed:
        replays.open("session-a", path)
    assert str(failed.value) == (
        f"the replay of {path.name} did not start: {path}: no controller state on /emma/state"
    )
    assert replays.running() == []


def test_a_replay_that_ended_by_itself_is_forgotten_and_started_anew(
    clock: FakeClock, tmp_path: Path
) -> None:
    replays = ReplaySessions(clock=clock.now, command=stand_in("ends"), reap_period_s=None)
    path = _recording(tmp_path)
    first = replays.open("session-a", path)
    first.process.wait(10)
    second = replays.open("session-a", path)
    assert second is not first
    second.process.wait(10)
    assert replays.reap() == [second] and replays.running() == []


def test_a_replay_deaf_to_sigterm_is_killed(clock: FakeClock, tmp_path: Path) -> None:
    replays = ReplaySessions(
        clock=clock.now, command=stand_in("deaf"), stop_timeout_s=0.5, reap_period_s=None
    )
    replay = replays.open("session-a", _recording(tmp_path))
    replays.close()
    assert replay.process.returncode == -9
    with pytest.raises(ReplayStartError, match="the station is stopping"):
        replays.open("session-a", _recording(tmp_path))


def test_emma_replay_serves_on_loopback_below_the_web_tier_until_the_station_closes(
    make_settings: Callable[..., Settings], clock: FakeClock, tmp_path: Path
) -> None:
    station = Station(make_settings(), clock=clock)
    try:
        session = record_session(tmp_path / "session")
        folder = station.settings.recordings_dir
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / session.path.name
        path.write_bytes(session.path.read_bytes())
        replay = station.replays.open("session-a", path, user="ana")
        page = urllib.request.urlopen(f"http://127.0.0.1:{replay.port}/", timeout=10).read()
        assert b"<title>Viser</title>" in page  # the replay's own viser server
        assert os.getpriority(os.PRIO_PROCESS, replay.process.pid) >= REPLAY_NICE
        assert any(f"REPLAY (not live) of {path.name}" in line for line in replay.output)
        # Only the gateway gets in (it sends the replay's key): not another local process.
        assert _first_message(replay.port, {REPLAY_KEY_HEADER: replay.key})
        for headers in ({}, {REPLAY_KEY_HEADER: "a guess"}):
            with pytest.raises(ConnectionClosed) as refused:
                _first_message(replay.port, headers)
            assert refused.value.rcvd is not None and refused.value.rcvd.code == 1008
    finally:
        station.close()
    assert replay.process.returncode == 0  # it stopped on SIGTERM, cleanly
    assert station.replays.running() == []


ORPHAN = r"""
import os, subprocess, sys
env = {**os.environ, "EMMA_REPLAY_KEY": "k", "EMMA_REPLAY_PARENT": str(os.getpid())}
child = subprocess.Popen(
    [sys.executable, "-m", "app.cli", "replay", sys.argv[1], "--port", "0"],
    env=env, stdout=subprocess.PIPE, text=True,
)
for line in child.stdout:
    if "Ctrl-C to stop" in line:
        break
print(child.pid, flush=True)
os.kill(os.getpid(), 9)  # the station, killed outright
"""
"""Stands for a station killed outright: starts a keyed `emma replay`, says its pid, dies."""


def test_a_replay_ends_when_the_station_that_started_it_is_killed(tmp_path: Path) -> None:
    import subprocess
    import time

    session = record_session(tmp_path / "session")
    parent = subprocess.run(
        [sys.executable, "-c", ORPHAN, str(session.path)],
        capture_output=True, text=True, timeout=120, cwd=Path(__file__).resolve().parents[2],
    )  # fmt: skip
    pid = int(parent.stdout.split()[-1])
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return  # gone, and (reparented) reaped by its new parent
        if state == "Z":
            return  # exited; its new parent has not reaped it yet
        time.sleep(0.1)
    os.kill(pid, 9)
    pytest.fail("the replay outlived the station that started it by 30 s")
