"""The replay's own viser server: the station's 3-D scene, drawn from a recording, and its
timeline.

The scene is the live UI's (`app.ui._scene.StationScene`: the same arm, tank, contents and
colours), posed from the recorded states; the panel is the timeline (`app.replay._panel`).
One thread draws: the playback thread (`_run`) advances the playhead by speed x wall time
and draws the state at that time, at most `MAX_FPS` times a second, skipping the states in
between to keep up; a seek, a step or a jump from the panel moves the playhead and wakes
it.

Nothing here commands: the replay has no controller, no station and no command path to
reach one (`tests/app/replay/test_replay_architecture.py` checks its imports), and its
only socket is viser's.

    app = ReplayApp(open_recording(path), host="127.0.0.1", port=8081)
    app.play(); app.step(+1); app.jump(("fault",), forward=True); app.stop()
"""

from __future__ import annotations

import contextlib
import errno
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import viser

from app.replay._panel import TimelinePanel
from app.replay.errors import PortInUseError, ReplayError
from app.replay.index import EventKind, RecordedWorld, Recording, open_recording
from app.replay.playhead import Playhead
from app.scene import palette
from app.ui import _viser_fixes
from app.ui._adapters import _scene_inputs
from app.ui._camera import camera_pose
from app.ui._connections import guard_with_key
from app.ui._scene import StationScene
from emma.arm.model import Model, default_model
from emma.control.state import ControllerState

DEFAULT_PORT = 8081
MAX_FPS = 60.0
"""Most scene updates a second while playing: what a browser draws (and viser sends) a
second; above the recording's 50 states a second, so that 1x shows every state."""
PANEL_HZ = 10.0
"""How often the read-outs refresh while playing (at once after a seek, step or jump)."""
POLL_S = 0.005
"""While playing, the playback thread looks this often for the next state to draw."""
IDLE_S = 0.5
"""While paused, it redraws this often (a seek, step or jump wakes it at once)."""
TARGET_NAME = "/replay/target"
TARGET_RADIUS_FT = 0.3


class ReplayApp:
    """A running replay of `recording` on its own viser server (`port`: the one bound).

    base_model: the arm and the empty tank each recorded world fills (default: the
    SPEC's). start: start the playback thread (tests drive `show` themselves without it).
    key: let in only the connections that carry it (`app.ui._connections`: the station's
    gateway, which serves this replay on its own port and sign-in); None: any.
    """

    def __init__(
        self,
        recording: Recording,
        *,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        base_model: Model | None = None,
        max_fps: float = MAX_FPS,
        panel_hz: float = PANEL_HZ,
        start: bool = True,
        key: str | None = None,
    ) -> None:
        self.recording = recording
        self.playhead = Playhead(recording.start_ns, recording.end_ns)
        self._base = default_model() if base_model is None else base_model
        self._frame_s = 1.0 / max_fps
        self._panel_s = 1.0 / panel_hz
        self._lock = threading.Lock()  # one drawing at a time
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self.frames = 0
        """Scene updates sent so far (a new state drawn): what `measure_playback` counts."""
        self.shown: int | None = None
        """The state drawn now (its index in the recording), or None before the first."""
        self._state: ControllerState | None = None
        self._world: RecordedWorld | None = recording.world_at(recording.start_ns)
        self._model = self._world.world.model(self._base) if self._world else self._base
        self._panel_at = 0.0
        self._thread = threading.Thread(target=self._run, name="emma-replay", daemon=True)

        check_port(host, port)
        _viser_fixes.apply()
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        if key is not None:  # before anything connects
            guard_with_key(self.server, key)
        if port != 0 and self.server.get_port() != port:  # viser took the next port
            self.server.stop()
            raise PortInUseError(port_in_use(port))
        try:
            self._build()
        except BaseException:
            self.server.stop()
            raise
        if start:
            self._thread.start()

    def _build(self) -> None:
        """The scene, the camera, the panel, and the first state drawn."""
        self.server.gui.configure_theme(
            show_share_button=False, control_width="medium", brand_color=(91, 42, 134)
        )
        self.scene = StationScene(self.server, self._model)
        self._target = self.server.scene.add_icosphere(
            TARGET_NAME, radius=TARGET_RADIUS_FT, color=palette.GHOST, visible=False
        )
        first = self.recording.state(0)
        overview = camera_pose("Overview", q=np.asarray(first.q_measured), model=self._model)
        self.server.initial_camera.position = tuple(overview.position)
        self.server.initial_camera.look_at = tuple(overview.look_at)
        self.panel = TimelinePanel(self.server.gui, self.recording, self)
        self.show(self.recording.start_ns)

    @property
    def port(self) -> int:
        return self.server.get_port()

    def stop(self) -> None:
        """Stop playback and the viser server."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self.server.stop()

    # ------------------------------------------------------------------ the timeline

    def play(self) -> None:
        self.playhead.play()
        self._wake.set()

    def pause(self) -> None:
        self.playhead.pause()
        self._redraw()

    def set_speed(self, speed: float) -> None:
        self.playhead.set_speed(speed)
        self.panel.show_speed(speed)

    def seek(self, t_ns: int) -> None:
        """Show the recording at `t_ns` (ns since the epoch)."""
        self.playhead.seek(t_ns)
        self._redraw()

    def seek_s(self, seconds: float) -> None:
        """Show the recording `seconds` after its first state."""
        self.seek(self.recording.start_ns + round(seconds * 1e9))

    def step(self, ticks: int) -> None:
        """Show the state `ticks` after (or, negative, before) the one shown; pauses."""
        self.playhead.pause()
        times = self.recording.times_ns
        k = self.recording.index_at(self.playhead.time_ns) + ticks
        self.seek(int(times[min(max(k, 0), len(times) - 1)]))

    def jump(self, kinds: tuple[EventKind, ...], forward: bool) -> bool:
        """Show the next (or previous) event of `kinds`; False if there is none."""
        now = self.playhead.time_ns
        recording = self.recording
        event = (
            recording.next_event(now, kinds) if forward else recording.previous_event(now, kinds)
        )
        if event is None:
            return False
        self.playhead.pause()
        self.seek(event.time_ns)
        return True

    def set_view(self, client: viser.ClientHandle, view: str) -> None:
        """Point `client`'s camera by preset `view` at the arm as shown."""
        state = self.recording.state(self.shown or 0)
        pose = camera_pose(view, q=np.asarray(state.q_measured), model=self._model)
        with client.atomic():
            client.camera.up_direction = tuple(pose.up)
            client.camera.position = tuple(pose.position)
            client.camera.look_at = tuple(pose.look_at)

    # ------------------------------------------------------------------ drawing

    def _redraw(self) -> None:
        if self._thread.is_alive():
            self._wake.set()  # the playback thread draws
        else:
            self.show(self.playhead.time_ns, panel=True)

    def show(self, t_ns: int, *, panel: bool = True) -> bool:
        """Draw the recording as it was at `t_ns`: the world, the arm and (with `panel`)
        the read-outs. True if another state was drawn."""
        with self._lock:
            recording = self.recording
            k = recording.index_at(t_ns)
            state = self._state if k == self.shown and self._state else recording.state(k)
            world = recording.world_at(t_ns)
            if world is not None and world is not self._world:
                self._world = world
                self._model = world.world.model(self._base)
                self.scene.set_contents(self._model.tank)
            drawn = k != self.shown
            if drawn:
                inputs = _scene_inputs(state)
                with self.server.atomic():
                    self.scene.set_arm(inputs.q_rad, inputs.status)
                    self.scene.set_commanded(inputs.q_commanded_ghost)
                    self.scene.set_path(inputs.path_ft)
                    if inputs.target_ft is not None:
                        self._target.position = np.asarray(inputs.target_ft, dtype=float)
                    self._target.visible = inputs.target_ft is not None
                self.shown, self._state = k, state
                self.frames += 1
            if panel:
                self._panel_at = time.monotonic()
                self.panel.show(
                    state, k=k, time_ns=t_ns, playing=self.playhead.playing, world=world
                )
            return drawn

    def _run(self) -> None:
        drawn_at = 0.0
        while not self._stopping.is_set():
            self._wake.clear()  # before drawing: a seek from now on wakes the next wait
            try:
                t_ns = self.playhead.advance()
                playing = self.playhead.playing
                now = time.monotonic()
                if not playing or now - drawn_at >= self._frame_s:
                    # At most `max_fps` states a second while playing (those in between
                    # skipped); the read-outs at their own rate, and at once when paused.
                    due = not playing or now - self._panel_at >= self._panel_s
                    if self.show(t_ns, panel=due):
                        drawn_at = now
            except Exception as error:  # the replay must outlive one bad frame
                print(f"emma replay: a frame failed: {type(error).__name__}: {error}",
                      file=sys.stderr)  # fmt: skip
            self._wake.wait(POLL_S if self.playhead.playing else IDLE_S)


def check_port(host: str, port: int) -> None:
    """`PortInUseError` if `port` on `host` is taken, `ReplayError` if it cannot be bound
    at all (viser would try port after port for ever)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except OSError as error:
        raise ReplayError(f"cannot listen on {host}: {error}") from None
    family, kind, proto, _, address = infos[0]
    with contextlib.closing(socket.socket(family, kind, proto)) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as asyncio binds
        try:
            probe.bind(address)
        except OSError as error:
            if error.errno == errno.EADDRINUSE:
                raise PortInUseError(port_in_use(port)) from None
            raise ReplayError(f"cannot listen on {host} port {port}: {error}") from None


def port_in_use(port: int) -> str:
    return f"port {port} is in use: choose another with --port"


class PlaybackRate(NamedTuple):
    """How fast a replay drew while it played: scene updates (frames) a second, and the
    states it went through (those not drawn were skipped to keep up)."""

    speed: float
    seconds: float
    frames: int
    states: int

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0


def measure_playback(
    recording: Recording, *, speed: float, seconds: float = 5.0, start_ns: int | None = None
) -> PlaybackRate:
    """Play `recording` at `speed` for `seconds` (or to its end) from `start_ns` (default
    its first state) on a replay server of its own (a free port), and count the frames
    drawn: what the benchmark reports as the replay's frame rate."""
    app = ReplayApp(recording, port=0)
    try:
        app.seek(recording.start_ns if start_ns is None else start_ns)
        app.set_speed(speed)
        time.sleep(0.1)  # the seek drawn
        frames, first = app.frames, app.recording.index_at(app.playhead.time_ns)
        started = time.monotonic()
        app.play()
        while time.monotonic() - started < seconds and app.playhead.playing:
            time.sleep(0.01)
        app.pause()
        elapsed = time.monotonic() - started
        last = app.recording.index_at(app.playhead.time_ns)
        return PlaybackRate(speed, elapsed, app.frames - frames, last - first)
    finally:
        app.stop()


def measure_replay(
    path: Path, *, seeks: int = 50, seed: int = 0, play_s: float = 5.0
) -> dict[str, Any]:
    """The replay's figures on recording `path`, for the benchmark: the time to open it
    (its index), to seek to `seeks` random times (each drawn: the state read, the scene
    and the read-outs), and the frames a second playing at 1x and 10x for `play_s` each.
    Times in ms; each figure's median, p99 and max."""
    started = time.perf_counter()
    recording = open_recording(path)
    open_ms = (time.perf_counter() - started) * 1e3
    try:
        app = ReplayApp(recording, port=0, start=False)  # a seek draws at once
        rng = np.random.default_rng(seed)
        seek_ms = []
        try:
            for t_ns in rng.integers(recording.start_ns, recording.end_ns + 1, size=seeks):
                started = time.perf_counter()
                app.seek(int(t_ns))
                seek_ms.append((time.perf_counter() - started) * 1e3)
        finally:
            app.stop()
        middle = (recording.start_ns + recording.end_ns) // 2
        rates = {
            f"{speed:g}x": measure_playback(recording, speed=speed, seconds=play_s, start_ns=middle)
            for speed in (1.0, 10.0)
        }
    finally:
        recording.close()
    return {
        "open_ms": round(open_ms, 1),
        "states": len(recording),
        "seek_ms": _figures(seek_ms),
        "fps": {
            name: {
                "fps": round(rate.fps, 1),
                "states_per_s": round(rate.states / rate.seconds, 1) if rate.seconds else 0.0,
                "seconds": round(rate.seconds, 2),
            }
            for name, rate in rates.items()
        },
    }


def _figures(values: list[float]) -> dict[str, float]:
    array = np.asarray(values, dtype=float)
    return {
        "p50": round(float(np.percentile(array, 50)), 2),
        "p99": round(float(np.percentile(array, 99)), 2),
        "max": round(float(array.max()), 2),
        "n": int(array.size),
    }


__all__ = [
    "DEFAULT_PORT",
    "PlaybackRate",
    "ReplayApp",
    "check_port",
    "measure_playback",
    "measure_replay",
]
