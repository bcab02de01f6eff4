"""The web tier's side of the door: start it, tell it what it needs, record what it did,
and start it again if it dies.

    door = DoorProcess(station, host="127.0.0.1", port=8080)
    door.start()          # binds the port (DoorError: what went wrong) and says ready
    door.upstream_path    # where the web tier (uvicorn) must listen
    door.stop()
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import shutil
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.door._proxy import Limits
from app.door.process import DoorConfig, run_door

if TYPE_CHECKING:
    from app.station import Station
    from app.tables import ActiveTable

log = logging.getLogger(__name__)

START_TIMEOUT_S = 60.0


class DoorError(Exception):
    """The door could not start (the port, the certificate): the message says why."""


class DoorProcess:
    """The door process of one station (see `app.door.process`)."""

    def __init__(
        self, station: Station, *, host: str, port: int, limits: Limits | None = None
    ) -> None:
        self._station = station
        self._host = host
        self._port = port
        self._limits = limits or Limits()
        # A folder only this user may enter (mkdtemp: 0700), short enough for a socket path.
        self._folder = Path(tempfile.mkdtemp(prefix="emma-door-"))
        self.upstream_path = str(self._folder / "web.sock")
        self.port: int | None = None
        self._process: Any = None
        self._conn: Any = None
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._buttons: set[str] = set()
        self.restarts = 0
        self._unsubscribe = station.subscribe_table(self._on_table)

    def start(self) -> int:
        """Start the door; the port it bound. `DoorError` when it cannot."""
        with self._lock:
            return self._spawn(self._port)

    def _spawn(self, port: int) -> int:
        context = multiprocessing.get_context("spawn")
        conn, child = context.Pipe(duplex=True)
        controller = self._station.controller
        config = DoorConfig(
            host=self._host,
            port=port,
            upstream_path=self.upstream_path,
            estop_address=controller.estop_address,  # type: ignore[attr-defined]
            settings=self._station.settings,
            board_memory=controller.board.memory,  # type: ignore[attr-defined]
            active_table=self._station.active_table.name,
            limits=self._limits,
        )
        process = context.Process(target=run_door, args=(config, child), name="emma-door")
        process.daemon = True
        process.start()
        child.close()
        if not conn.poll(START_TIMEOUT_S):
            process.kill()
            raise DoorError(f"the door process did not start within {START_TIMEOUT_S:g} s")
        try:
            message = conn.recv()
        except EOFError:
            raise DoorError(f"the door process exited (code {process.exitcode})") from None
        if message[0] != "ready":
            process.join(timeout=5.0)
            raise DoorError(str(message[1]))
        self._process, self._conn = process, conn
        self.port = int(message[1])
        for uuid in self._buttons:
            self._send(("estop-button", uuid, True))
        threading.Thread(
            target=self._read, args=(conn, process), name="emma-door", daemon=True
        ).start()
        return self.port

    def _read(self, conn: Any, process: Any) -> None:
        """Record what the door did; start it again if it dies."""
        station = self._station
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                break
            if message[0] == "estop":
                _, identity, source, params = message
                station.audit.record("estop", identity, source, params)
        process.join(timeout=5.0)
        if self._stopping.is_set():
            return
        log.error("the door process exited (code %s): starting it again", process.exitcode)
        with self._lock:
            if self._stopping.is_set():
                return
            self.restarts += 1
            try:
                self._spawn(self.port or self._port)
            except DoorError as error:
                log.error("the door could not start again: %s", error)

    def _send(self, message: tuple[Any, ...]) -> None:
        conn = self._conn
        if conn is not None:
            with contextlib.suppress(OSError, ValueError):
                conn.send(message)

    def _on_table(self, active: ActiveTable) -> None:
        self._send(("table", active.name))

    def estop_button(self, uuid: str, *, present: bool) -> None:
        """The UI drew (or removed) an E-STOP button: its presses take the door's lane."""
        with self._lock:
            (self._buttons.add if present else self._buttons.discard)(uuid)
            self._send(("estop-button", uuid, present))

    @property
    def alive(self) -> bool:
        return self._process is not None and self._process.is_alive()

    def stop(self) -> None:
        """Stop the door (its connections close) and remove its folder."""
        self._stopping.set()
        self._unsubscribe()
        with self._lock:
            process, conn = self._process, self._conn
        if process is not None:
            self._send(("stop",))
            process.join(timeout=5.0)
            if process.is_alive():
                process.kill()
                process.join(timeout=2.0)
        if conn is not None:
            with contextlib.suppress(OSError):
                conn.close()
        shutil.rmtree(self._folder, ignore_errors=True)
