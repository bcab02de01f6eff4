"""The replays the station serves at `/replay/<name>`: one `emma replay` process per
(browser session, recording), on a loopback port, stopped once nothing uses it.

    replays = ReplaySessions()
    replay = replays.open(owner, path)   # started (its port known), or the one running
    with replays.using(replay):          # a websocket passes the page's messages meanwhile
        ...                              # ws://127.0.0.1:{replay.port}
    replays.reap()                       # stop those unused for `idle_s` (a thread does)
    replays.close()                      # stop them all (`Station.close`)

Each replay runs in a process of its own, `python -m app.cli replay FILE --port 0 --host
127.0.0.1`, never in the web tier's: reading a recording and drawing its scene is steady
work, and the web tier's interpreter runs the heartbeat and the e-stop path. The replay is
a separate program with no command path (`app.replay`): nothing a replay page does reaches
the arm. Its viser server lets in only the connections that carry the key it was given
(`EMMA_REPLAY_KEY`; the gateway sends it), so a process that finds its port gets nothing.
At most `limit` run at once; one is stopped (SIGTERM, then SIGKILL) when no
websocket has used it for `idle_s`, when its process ends by itself it is forgotten, and
all are stopped when the station stops.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import secrets
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from app.errors import ReplayStartError, TooManyReplaysError
from app.ui._connections import REPLAY_KEY_ENV, REPLAY_PARENT_ENV

log = logging.getLogger("emma.replays")

MAX_REPLAYS = 4
"""Replays at once (each a process of a few hundred MB while it draws)."""
IDLE_S = 60.0
"""A replay no websocket has used for this long is stopped."""
START_TIMEOUT_S = 120.0
"""How long a replay may take to say its port (a file without an index is first copied
into an indexed one: some 20 s an hour of recording)."""
STOP_TIMEOUT_S = 5.0
"""How long a replay has to end after SIGTERM before it is killed."""
REAP_PERIOD_S = 5.0
"""How often the idle replays are looked for."""
REPLAY_NICE = 10
"""A replay's nice: below the web tier and the controller, as the picture workers."""
OUTPUT_LINES = 20
"""The last lines of a replay's output kept, to say why it did not start."""

_ANNOUNCED = "REPLAY (not live) of "
_URL = re.compile(r"http://127\.0\.0\.1:([0-9]{1,5})/")
"""The line `emma replay` prints after its REPLAY line: the port it bound."""

Command = Callable[[Path], list[str]]


def replay_command(path: Path) -> list[str]:
    """The command of the replay of recording `path`: loopback, any free port."""
    return [sys.executable, "-m", "app.cli", "replay", str(path), "--port", "0",
            "--host", "127.0.0.1"]  # fmt: skip


@dataclass(eq=False)
class Replay:
    """One replay process: whose (`owner`: an opaque key, never logged; `user`: a name
    for the log), of which recording, on which port."""

    owner: str
    user: str
    path: Path
    process: subprocess.Popen[str]
    last_used: float
    key: str = field(default="", repr=False)
    """What its viser server lets in (`app.ui._connections.REPLAY_KEY_HEADER`): only the
    gateway, never another process that finds its port."""
    port: int | None = None
    """The loopback port of its viser server, once it said it."""
    sockets: int = 0
    """The websockets passing messages to it now."""
    ready: threading.Event = field(default_factory=threading.Event)
    """Set when its port is known, or when it ended without one."""
    output: deque[str] = field(default_factory=lambda: deque(maxlen=OUTPUT_LINES))

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def running(self) -> bool:
        return self.process.poll() is None

    def why_not_started(self) -> str:
        """Its own last words (what `emma replay` printed), or its exit status."""
        said = [line for line in self.output if line.startswith("emma replay: ")]
        if said:
            return said[-1].removeprefix("emma replay: ")
        status = self.process.poll()
        return "it did not say its port" if status is None else f"it exited with status {status}"

    def _read(self) -> None:
        """Read its output to its end (so that it never blocks on a full pipe): the port,
        then whatever else it says, into the station's log."""
        stream = self.process.stdout
        assert stream is not None
        announced = False
        try:
            with stream:
                for raw in stream:
                    line = raw.rstrip()
                    self.output.append(line)
                    if line.startswith(_ANNOUNCED):
                        announced = True
                        log.info("replay for %s: %s", self.user, line)
                    elif announced and self.port is None and (found := _URL.search(line)):
                        self.port = int(found.group(1))
                        self.ready.set()
                    elif line.startswith("emma replay: "):
                        log.warning("replay %s: %s", self.name, line.removeprefix("emma replay: "))
        except (OSError, ValueError):  # the pipe closed under us
            pass
        finally:
            self.ready.set()


class ReplaySessions:
    """The station's replay processes (see the module's docstring).

    limit: most at once. idle_s: a replay unused this long is stopped. clock: seconds
    (for the idle time; a test's fake, `FakeClock.now`). command: the replay's command
    line for a recording (a test's stand-in). reap_period_s: how often a thread stops the
    idle ones (None: no thread; the caller calls `reap`).
    """

    def __init__(
        self,
        *,
        limit: int = MAX_REPLAYS,
        idle_s: float = IDLE_S,
        clock: Callable[[], float] = time.monotonic,
        command: Command = replay_command,
        start_timeout_s: float = START_TIMEOUT_S,
        stop_timeout_s: float = STOP_TIMEOUT_S,
        reap_period_s: float | None = REAP_PERIOD_S,
    ) -> None:
        self.limit = limit
        self.idle_s = idle_s
        self._clock = clock
        self._command = command
        self._start_timeout_s = start_timeout_s
        self._stop_timeout_s = stop_timeout_s
        self._reap_period_s = reap_period_s
        self._lock = threading.Lock()
        self._replays: dict[tuple[str, str], Replay] = {}
        self._closed = threading.Event()
        self._reaper: threading.Thread | None = None

    def running(self) -> list[Replay]:
        """The replays started and not stopped, oldest first."""
        with self._lock:
            return list(self._replays.values())

    def open(self, owner: str, path: Path, *, user: str = "someone") -> Replay:
        """The replay of recording `path` for `owner` (a key of a browser session or a
        user; `user` names them in the log): the one running, else a new process, once it
        has said its port (blocks meanwhile: call it off the event loop).
        `TooManyReplaysError` at the limit, `ReplayStartError` when it did not start (its
        own words) or the station is stopping."""
        key = (owner, path.name)
        with self._lock:
            if self._closed.is_set():
                raise ReplayStartError("the station is stopping: no replay starts now")
            replay = self._replays.get(key)
            if replay is not None and replay.ready.is_set() and not replay.running:
                del self._replays[key]  # it ended by itself: a new one
                replay = None
            if replay is None:
                if len(self._replays) >= self.limit:
                    raise TooManyReplaysError(
                        f"the station runs {self.limit} replays at once, the most it may: "
                        f"each stops {self.idle_s:g} s after its last tab closes; close "
                        "one, or try again in a minute"
                    )
                replay = self._replays[key] = self._spawn(owner, user, path)
                self._start_reaper()
            replay.last_used = self._clock()
        if not replay.ready.wait(self._start_timeout_s) or replay.port is None:
            why = replay.why_not_started() if replay.ready.is_set() else (
                f"it did not say its port within {self._start_timeout_s:g} s"
            )  # fmt: skip
            self._forget(replay)
            _stop([replay], self._stop_timeout_s)
            raise ReplayStartError(f"the replay of {path.name} did not start: {why}")
        return replay

    @contextlib.contextmanager
    def using(self, replay: Replay) -> Iterator[Replay]:
        """While the block runs, `replay` is in use (a websocket to it is open)."""
        with self._lock:
            replay.sockets += 1
            replay.last_used = self._clock()
        try:
            yield replay
        finally:
            with self._lock:
                replay.sockets -= 1
                replay.last_used = self._clock()

    def reap(self) -> list[Replay]:
        """Stop the replays unused for `idle_s`, forget those that ended; returns both."""
        now = self._clock()
        with self._lock:
            gone = [
                r
                for r in self._replays.values()
                # One still starting is left to `open`'s own time limit.
                if r.ready.is_set()
                and (not r.running or (r.sockets == 0 and now - r.last_used >= self.idle_s))
            ]
            for replay in gone:
                self._replays.pop((replay.owner, replay.name), None)
        for replay in gone:
            if replay.running:
                log.info("replay %s for %s: unused for %g s, stopped", replay.name,
                         replay.user, self.idle_s)  # fmt: skip
        _stop(gone, self._stop_timeout_s)
        return gone

    def close(self) -> None:
        """Stop every replay (SIGTERM to all, then SIGKILL to those still running after
        `stop_timeout_s`); no replay starts after. Idempotent."""
        with self._lock:
            self._closed.set()
            replays = list(self._replays.values())
            self._replays.clear()
        _stop(replays, self._stop_timeout_s)
        reaper = self._reaper
        if reaper is not None and reaper is not threading.current_thread():
            reaper.join(timeout=self._stop_timeout_s)

    # ------------------------------------------------------------------ processes

    def _spawn(self, owner: str, user: str, path: Path) -> Replay:
        key = secrets.token_urlsafe(24)
        try:
            process = subprocess.Popen(
                self._command(path.resolve()),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                encoding="utf-8",
                errors="replace",
                env={
                    **os.environ,
                    "PYTHONIOENCODING": "utf-8",
                    REPLAY_KEY_ENV: key,
                    REPLAY_PARENT_ENV: str(os.getpid()),
                },
            )
        except OSError as error:
            raise ReplayStartError(f"the replay of {path.name} did not start: {error}") from None
        with contextlib.suppress(OSError):  # below the web tier (it inherited its nice)
            os.setpriority(os.PRIO_PROCESS, process.pid, REPLAY_NICE)
        replay = Replay(owner, user, path, process, last_used=self._clock(), key=key)
        threading.Thread(
            target=replay._read, name=f"emma-replay-{process.pid}", daemon=True
        ).start()
        return replay

    def _forget(self, replay: Replay) -> None:
        with self._lock:
            if self._replays.get((replay.owner, replay.name)) is replay:
                del self._replays[(replay.owner, replay.name)]

    def _start_reaper(self) -> None:
        if self._reap_period_s is None or self._reaper is not None:
            return
        self._reaper = threading.Thread(target=self._reap_loop, name="emma-replays", daemon=True)
        self._reaper.start()

    def _reap_loop(self) -> None:
        assert self._reap_period_s is not None
        while not self._closed.wait(self._reap_period_s):
            try:
                self.reap()
            except Exception:  # one bad stop never ends the reaping
                log.exception("stopping an idle replay failed")


def _stop(replays: list[Replay], timeout_s: float) -> None:
    """SIGTERM to each running replay, then SIGKILL to those still running after
    `timeout_s` (its reader thread then reads its output to the end)."""
    for replay in replays:
        if replay.running:
            with contextlib.suppress(OSError):
                replay.process.terminate()
    deadline = time.monotonic() + timeout_s
    for replay in replays:
        try:
            replay.process.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            log.warning("replay %s did not end on SIGTERM: killed", replay.name)
            with contextlib.suppress(OSError):
                replay.process.kill()
            replay.process.wait()
