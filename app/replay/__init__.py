"""Replay of a flight recording: the station's 3-D scene, read-only, with a timeline.

    from app.replay import ReplayApp, open_recording
    recording = open_recording(path)          # the index: states, events, audit, worlds
    recording.state_at(t_ns)                  # the state as it was then, bit for bit
    app = ReplayApp(recording, port=8081)     # its own viser server: play, seek, step, jump
    app.stop(); recording.close()

`emma replay FILE.mcap` runs it. A replay never commands: it has no controller, no station
and no command path to one, only the recording and a viser server of its own.
"""

from app.replay.errors import NoStatesError, NotARecordingError, PortInUseError, ReplayError
from app.replay.index import (
    AuditEntry,
    Event,
    EventKind,
    RecordedWorld,
    Recording,
    open_recording,
)
from app.replay.playhead import SPEEDS, Playhead
from app.replay.server import (
    DEFAULT_PORT,
    PlaybackRate,
    ReplayApp,
    measure_playback,
    measure_replay,
)

__all__ = [
    "DEFAULT_PORT",
    "SPEEDS",
    "AuditEntry",
    "Event",
    "EventKind",
    "NoStatesError",
    "NotARecordingError",
    "PlaybackRate",
    "Playhead",
    "PortInUseError",
    "RecordedWorld",
    "Recording",
    "ReplayApp",
    "ReplayError",
    "measure_playback",
    "measure_replay",
    "open_recording",
]
