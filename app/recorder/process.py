"""The flight recorder: a process of its own that writes every published state to MCAP.

The controller's tick publishes each state (pickled, as for the station's board) into a
ring of `app.control.board.RING_SLOTS` slots in shared memory (`StateBoard.create_ring`)
and goes on: it never waits for the recorder, let alone a disk. The recorder process
reads the ring in turn, state by state, and writes each one's messages
(`app.recorder.channels`) to the recordings folder (`app.recorder.files`). Ten seconds
of states fit the ring; a recorder that falls further behind (a disk that stalls that
long) loses the oldest, and the recording says how many (a log message), never silently.

    recorder = RecorderProcess(ring, folder, settings); recorder.start() ... recorder.stop()

Its own process, not a thread of the web tier: encoding 50 states a second is steady work,
and the web tier's interpreter also runs the station's heartbeat.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import pickle
import signal
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from foxglove import messages as fox

from app.control.board import StateBoard
from app.recorder.channels import CHANNELS, LOG, state_messages
from app.recorder.files import RecordingFiles
from emma.control.state import ControllerState

log = logging.getLogger("emma.recorder")

POLL_S = 0.02
"""How often the recorder looks for new states (each look takes every one published)."""


class Recorder:
    """Reads `ring` in turn and writes each state's messages to `files`.

    wall_offset_s: added to a state's `time_s` (the controller's monotonic clock) to give
    its time since the epoch, the recording's log time.
    """

    def __init__(self, ring: StateBoard, files: RecordingFiles, wall_offset_s: float) -> None:
        self.ring = ring
        self.files = files
        self.wall_offset_s = wall_offset_s
        self.next_seq = ring.sequence + 1
        """The next state to record (the ring's states from before the recorder are not)."""
        self.recorded = 0
        self.lost = 0
        self._previous: ControllerState | None = None

    def poll(self) -> int:
        """Record every state published since the last poll; how many."""
        newest = self.ring.sequence
        count = 0
        while self.next_seq <= newest:
            data = self.ring.read(self.next_seq)
            if data is None:  # overwritten: the writer went round the ring past us
                oldest = max(self.next_seq + 1, self.ring.sequence - self.ring.slots + 2)
                self._lose(oldest - self.next_seq)
                self.next_seq = oldest
                continue
            self._record(pickle.loads(data))
            self.next_seq += 1
            count += 1
        return count

    def _record(self, state: ControllerState) -> None:
        wall_s = state.time_s + self.wall_offset_s
        at = round(wall_s * 1e9)
        for topic, data in state_messages(state, self._previous, wall_s):
            self.files.write(topic, at, data)
        self._previous = state
        self.recorded += 1

    def _lose(self, n: int) -> None:
        self.lost += n
        text = f"{n} states not recorded: the recorder fell behind the ring of {self.ring.slots}"
        log.warning("%s", text)
        wall_s = time.time()
        stamp = fox.Timestamp.from_epoch_secs(wall_s)
        message = fox.Log(timestamp=stamp, level=fox.LogLevel.Warning, message=text, name="emma")
        self.files.write(LOG, round(wall_s * 1e9), bytes(message.encode()))
        self._previous = None

    def on_new_file(self, files: RecordingFiles) -> None:
        """A new file starts whole: its log says again what holds (the e-stop, a fault,
        the stop reasons) as of its first state, as if nothing came before."""
        self._previous = None


@dataclass(frozen=True)
class RecorderConfig:
    """What the recorder process is started with."""

    ring_memory: Any
    folder: Path
    max_bytes: int
    file_bytes: int
    file_seconds: float
    chunk_bytes: int = 1 << 20


def run_recorder(config: RecorderConfig, stop: Connection) -> None:
    """The recorder process's main function: records until the station says stop (a
    message on `stop`), the station is gone (its end closed) or SIGTERM comes, then records
    what is left and closes the file cleanly."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the station decides
    terminated: list[int] = []
    signal.signal(signal.SIGTERM, lambda number, _: terminated.append(number))
    logging.basicConfig(level=logging.INFO, format="emma recorder: %(message)s")
    ring = StateBoard(config.ring_memory)
    recorder: Recorder | None = None
    files = RecordingFiles(
        config.folder,
        CHANNELS,
        max_bytes=config.max_bytes,
        file_bytes=config.file_bytes,
        file_seconds=config.file_seconds,
        chunk_bytes=config.chunk_bytes,
        on_new_file=lambda f: recorder.on_new_file(f) if recorder is not None else None,
    )
    recorder = Recorder(ring, files, wall_offset_s=time.time() - time.monotonic())
    try:
        # A pipe, not an Event: a recorder killed while it waits on an Event's lock would
        # leave the station's `set` waiting for ever.
        while not terminated and not stop.poll(POLL_S):
            recorder.poll()
        recorder.poll()
    finally:
        files.close()


class RecorderProcess:
    """The station's recorder process: started beside the controller, stopped after it."""

    def __init__(
        self,
        ring: StateBoard,
        folder: Path,
        *,
        max_bytes: int,
        file_bytes: int,
        file_seconds: float,
        chunk_bytes: int = 1 << 20,
    ) -> None:
        self.config = RecorderConfig(
            ring.memory, folder, max_bytes, file_bytes, file_seconds, chunk_bytes
        )
        context = multiprocessing.get_context("spawn")
        self._stop, child = context.Pipe(duplex=False)[::-1]
        self._child = child
        self._process = context.Process(
            target=run_recorder, args=(self.config, child), name="emma-recorder"
        )
        self._process.daemon = True

    def start(self) -> None:
        self._process.start()
        self._child.close()

    @property
    def alive(self) -> bool:
        return self._process.is_alive()

    @property
    def pid(self) -> int | None:
        return self._process.pid

    def stop(self, timeout_s: float = 10.0) -> None:
        """Record what is left, close the file cleanly, end the process."""
        with contextlib.suppress(OSError):
            self._stop.send("stop")
        self._process.join(timeout_s)
        if self._process.is_alive():
            log.warning("the recorder did not finish within %.0f s: killed", timeout_s)
            with contextlib.suppress(OSError):
                self._process.kill()
            self._process.join(2.0)
        self._stop.close()


__all__ = ["Recorder", "RecorderProcess", "run_recorder"]
