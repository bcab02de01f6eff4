"""The flight recorder: a process of its own that writes every published state to MCAP.

The controller's tick publishes each state (pickled, as for the station's board) into a
ring of `app.control.board.RING_SLOTS` slots in shared memory (`StateBoard.create_ring`)
and goes on: it never waits for the recorder, let alone a disk. The recorder process
reads the ring in turn, state by state, and writes each one's messages
(`app.recorder.channels`) to the recordings folder (`app.recorder.files`) and, with
`emma serve --foxglove`, to the live Foxglove server (`app.recorder.live`). Ten seconds
of states fit the ring; a recorder that falls further behind (a disk that stalls that
long) loses the oldest, and the recording says how many (a log message), never silently.

Beside the states it writes the world the station runs (the station sends each new
revision's file) and the audit trail's records, read from the store read-only as they
are added, so that a recording says who commanded what as well as what the arm did.

    recorder = RecorderProcess(RecorderConfig(ring.memory, model, folder, ...))
    recorder.start(); recorder.world(path); ...; recorder.stop()

Its own process, not a thread of the web tier: encoding 50 states a second is steady work,
and the web tier's interpreter also runs the station's heartbeat.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import pickle
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from datetime import datetime
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, Protocol

from foxglove import messages as fox

from app.access.audit import AuditReader, AuditRecord
from app.control.board import StateBoard
from app.recorder.channels import (
    AUDIT,
    CHANNELS,
    LOG,
    STATE,
    audit_message,
    events,
    log_message,
    state_messages,
    world_messages,
)
from app.recorder.files import RecordingFiles
from app.recorder.read import log_time_of
from emma.arm.model import Model
from emma.control.state import ControllerState
from emma.world.file import World, load_world

log = logging.getLogger("emma.recorder")

POLL_S = 0.02
"""How often the recorder looks for new states (each look takes every one published)."""
AUDIT_POLL_S = 0.25
"""How often it looks for new audit records."""
START_TIMEOUT_S = 30.0
"""How long the station waits for the recorder to say it is running (an interpreter's
start and foxglove-sdk's import on a loaded machine)."""


class Output(Protocol):
    """Where messages go: the recordings folder, the live server."""

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None: ...


class Recorder:
    """Reads `ring` in turn and writes each state's messages to `files` (None: no files)
    and `live` (None: no live server), with the audit trail's new records from `audit`.

    model: the arm and its tank (its contents replaced by each world `set_world` is
    given). wall_offset_s: added to a state's `time_s` (the controller's monotonic clock)
    to give its time since the epoch, the recording's log time.
    """

    def __init__(
        self,
        ring: StateBoard,
        model: Model,
        wall_offset_s: float,
        *,
        files: RecordingFiles | None = None,
        live: Any = None,
        audit: AuditReader | None = None,
    ) -> None:
        self.ring = ring
        self.base = model
        self.model = model
        self.files = files
        self.live = live
        self.audit = audit
        self.wall_offset_s = wall_offset_s
        self.next_seq = ring.sequence + 1
        """The next state to record (the ring's states from before the recorder are not)."""
        self.audit_seq = audit.last_seq() if audit is not None else 0
        """The last audit record written (those from before the recorder are not)."""
        self.recorded = 0
        self.lost = 0
        self._previous: ControllerState | None = None
        self._world: list[tuple[str, bytes]] = []
        self._outputs: list[Output] = [o for o in (files, live) if o is not None]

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
        if self.live is not None and self.live.resend_due():
            self._write_world([self.live], _now_ns())
        return count

    def poll_audit(self) -> int:
        """Write the audit records stored since the last look; how many."""
        if self.audit is None:
            return 0
        records = self.audit.after(self.audit_seq)
        for record in records:
            self._emit(AUDIT, audit_time_ns(record), audit_message(record))
            self.audit_seq = record.seq
        return len(records)

    def set_world(self, world: World) -> None:
        """The station now runs `world`: the scene and the world's channel say so."""
        self.model = world.model(self.base)
        at = _now_ns()
        self._world = world_messages(self.model, world, at / 1e9)
        # A file yet to start writes the world first anyway (`on_new_file`).
        files = self.files
        self._write_world([o for o in self._outputs if o is not files or files.is_open], at)

    def _write_world(self, outputs: list[Output], at: int) -> None:
        for output in outputs:
            for topic, data in self._world:
                output.write(topic, at, data)

    def _emit(self, topic: str, at: int, data: bytes) -> None:
        for output in self._outputs:
            output.write(topic, at, data)

    def _record(self, state: ControllerState) -> None:
        wall_s = state.time_s + self.wall_offset_s
        at = round(wall_s * 1e9)
        for topic, data in state_messages(self.model, state, self._previous, wall_s):
            self._emit(topic, at, data)
        self._previous = state
        self.recorded += 1

    def _lose(self, n: int) -> None:
        self.lost += n
        text = f"{n} states not recorded: the recorder fell behind the ring of {self.ring.slots}"
        log.warning("%s", text)
        wall_s = time.time()
        self._emit(LOG, round(wall_s * 1e9), log_message(wall_s, fox.LogLevel.Warning, text))
        self._previous = None

    def on_new_file(self, files: RecordingFiles, at: int) -> None:
        """A new file starts whole: the world first, then its log says again what holds
        (the e-stop, a fault, the stop reasons) as of the last state, so that the file
        opens alone."""
        self._write_world([files], at)
        for level, text in events(self._previous, None) if self._previous else ():
            files.write(LOG, at, log_message(at / 1e9, level, text))


def open_recorder(
    ring: StateBoard,
    model: Model,
    wall_offset_s: float,
    folder: Path | None,
    *,
    max_bytes: int,
    file_bytes: int,
    file_seconds: float,
    chunk_bytes: int = 1 << 20,
    clock: Callable[[], float] = time.monotonic,
    live: Any = None,
    audit: AuditReader | None = None,
) -> Recorder:
    """A recorder as the recorder process runs it: writing the files of `folder` (None:
    none), each opening with the world and what holds, rotating only between states."""
    recorder: Recorder | None = None

    def on_new_file(files: RecordingFiles, at: int) -> None:
        if recorder is not None:
            recorder.on_new_file(files, at)

    files = None
    if folder is not None:
        files = RecordingFiles(
            folder,
            CHANNELS,
            max_bytes=max_bytes,
            file_bytes=file_bytes,
            file_seconds=file_seconds,
            chunk_bytes=chunk_bytes,
            on_new_file=on_new_file,
            boundary=STATE,
            clock=clock,
        )
    recorder = Recorder(ring, model, wall_offset_s, files=files, live=live, audit=audit)
    return recorder


def audit_time_ns(record: AuditRecord) -> int:
    """When `record` was stored, in ns since the epoch (its log time in a recording)."""
    return log_time_of(datetime.fromisoformat(record.at))


def _now_ns() -> int:
    return time.time_ns()


@dataclass(frozen=True)
class RecorderConfig:
    """What the recorder process is started with.

    folder: the recordings folder (None: no files, the live server only). data: the
    station's data folder (its audit trail; None: no audit records). live: the live
    Foxglove server's (host, port), or None.
    """

    ring_memory: Any
    model: Model
    folder: Path | None
    max_bytes: int
    file_bytes: int
    file_seconds: float
    data: Path | None = None
    live: tuple[str, int] | None = None
    chunk_bytes: int = 1 << 20


def run_recorder(config: RecorderConfig, pipe: Connection) -> None:
    """The recorder process's main function: says ("ready", live port or None) on `pipe`
    (or ("error", why) and ends), then records until the station says stop (a message on
    `pipe`), the station is gone (its end closed) or SIGTERM comes, then records what is
    left and closes the file cleanly. The station sends ("world", path) as its world
    changes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the station decides
    terminated: list[int] = []
    signal.signal(signal.SIGTERM, lambda number, _: terminated.append(number))
    logging.basicConfig(level=logging.INFO, format="emma recorder: %(message)s")
    ring = StateBoard(config.ring_memory)
    recorder: Recorder | None = None
    live = audit = None
    try:
        if config.live is not None:
            from app.recorder.live import LiveServer

            live = LiveServer(CHANNELS, *config.live)
        audit = AuditReader(config.data) if config.data is not None else None
        recorder = open_recorder(
            ring,
            config.model,
            time.time() - time.monotonic(),
            config.folder,
            max_bytes=config.max_bytes,
            file_bytes=config.file_bytes,
            file_seconds=config.file_seconds,
            chunk_bytes=config.chunk_bytes,
            live=live,
            audit=audit,
        )
    except Exception as error:
        pipe.send(("error", str(error) or type(error).__name__))
        _close(live, audit)
        return
    pipe.send(("ready", None if live is None else live.port))
    try:
        _loop(recorder, pipe, terminated)
    finally:
        _close(recorder.files, live, audit)


def _loop(recorder: Recorder, pipe: Connection, terminated: list[int]) -> None:
    # A pipe, not an Event: a recorder killed while it waits on an Event's lock would
    # leave the station's `set` waiting for ever.
    next_audit = 0.0
    while not terminated:
        if pipe.poll(POLL_S):
            try:
                message = pipe.recv()
            except EOFError:  # the station is gone
                break
            if message == "stop":
                break
            _on_message(recorder, message)
        recorder.poll()
        if time.monotonic() >= next_audit:
            recorder.poll_audit()
            next_audit = time.monotonic() + AUDIT_POLL_S
    recorder.poll()
    recorder.poll_audit()


def _on_message(recorder: Recorder, message: Any) -> None:
    kind, value = message
    if kind == "world":
        try:
            recorder.set_world(load_world(value))
        except Exception as error:
            log.warning("could not record the world %s: %s", value, error)


def _close(*closables: Any) -> None:
    for item in closables:
        if item is not None:
            with contextlib.suppress(Exception):
                item.close()


class RecorderStartError(RuntimeError):
    """The recorder could not start (its live server's port, its folder): why."""


class RecorderProcess:
    """The station's recorder process: started beside the controller, stopped after it,
    and started again if it dies (the states in between are not recorded, and the log
    says so)."""

    def __init__(self, config: RecorderConfig) -> None:
        self.config = config
        self._lock = threading.Lock()
        self._sending = threading.Lock()  # world edits come from any thread
        self._stopping = threading.Event()
        self._process: Any = None
        self._pipe: Connection | None = None
        self._world: str | None = None
        self.restarts = 0
        self.problem: str | None = None
        """Why the recorder is not running (None while it runs)."""
        self.live_port: int | None = None
        """The live server's port once started (the one asked for, or the free one found)."""

    def start(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Start the process and wait until it says it runs; `RecorderStartError` if it
        cannot (the message says why)."""
        with self._lock:
            self._spawn(timeout_s)

    def _spawn(self, timeout_s: float) -> None:
        context = multiprocessing.get_context("spawn")
        pipe, child = context.Pipe(duplex=True)
        process = context.Process(
            target=run_recorder, args=(self.config, child), name="emma-recorder"
        )
        process.daemon = True
        process.start()
        child.close()
        answer: Any = ("error", f"it did not start within {timeout_s:.0f} s")
        with contextlib.suppress(EOFError, OSError):
            if pipe.poll(timeout_s):
                answer = pipe.recv()
        if answer[0] != "ready":
            process.kill()
            process.join(2.0)
            pipe.close()
            raise RecorderStartError(str(answer[1]))
        self._process, self._pipe = process, pipe
        self.live_port = answer[1]
        if self.config.live is not None and answer[1] is not None:
            # Started again, it serves on the same port (the free one found the first time).
            self.config = replace(self.config, live=(self.config.live[0], int(answer[1])))
        self.problem = None
        if self._world is not None:
            self._send(("world", self._world))
        threading.Thread(
            target=self._watch, args=(process,), name="emma-recorder-watch", daemon=True
        ).start()

    def _watch(self, process: Any) -> None:
        process.join()
        if self._stopping.is_set():
            return
        self.problem = f"the flight recorder exited (code {process.exitcode})"
        log.error("%s: starting it again (the states meanwhile are not recorded)", self.problem)
        with self._lock:
            if self._stopping.is_set():
                return
            self.restarts += 1
            try:
                self._spawn(START_TIMEOUT_S)
            except RecorderStartError as error:
                self.problem = f"the flight recorder could not start again: {error}"
                log.error("%s", self.problem)

    def world(self, path: Path) -> None:
        """The station now runs the world of file `path` (self-contained)."""
        self._world = str(path)
        self._send(("world", self._world))

    def _send(self, message: object) -> None:
        pipe = self._pipe
        if pipe is not None:
            with self._sending, contextlib.suppress(OSError, ValueError):  # closed: stopped
                pipe.send(message)

    @property
    def alive(self) -> bool:
        return self._process is not None and self._process.is_alive()

    @property
    def pid(self) -> int | None:
        return None if self._process is None else self._process.pid

    def stop(self, timeout_s: float = 10.0) -> None:
        """Record what is left, close the file cleanly, end the process."""
        self._stopping.set()
        with self._lock:
            process, pipe = self._process, self._pipe
        if process is None or pipe is None:
            return
        self._send("stop")
        process.join(timeout_s)
        if process.is_alive():
            log.warning("the recorder did not finish within %.0f s: killed", timeout_s)
            with contextlib.suppress(OSError):
                process.kill()
            process.join(2.0)
        pipe.close()


__all__ = [
    "Recorder",
    "RecorderConfig",
    "RecorderProcess",
    "RecorderStartError",
    "audit_time_ns",
    "open_recorder",
    "run_recorder",
]
