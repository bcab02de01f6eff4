"""The door process: the station's public port, in a process of its own.

`run_door` is its entry point (spawned by `app.door.client.DoorProcess`). It binds the
station's port (TLS there, when the station has a certificate), and serves every
connection with `app.door._proxy.Downstream` on one event loop (uvloop). Nothing else runs
in it: no route, no UI, no heavy work, so that what arrives here is read at once, however
busy the web tier is.

The e-stop lane: `POST /api/v1/estop` is answered here. The door names the sender (the
same credentials as the web tier reads), sends the e-stop datagram to the controller from
a socket of its own, answers with the first state that shows the stop latched (read from
the controller's state board in shared memory), and tells the web tier, which records it
in the audit trail. The UI's E-STOP button takes the same lane: the door reads the
browser's websocket messages, and a press of a button the web tier named as an e-stop
sends the datagram before the message even reaches the UI.

Messages with the web tier, over the pipe: in, `("table", name)` (the active table, for
the state it answers), `("estop-button", uuid, add)`, `("stop",)`; out, `("ready", port)`,
`("failed", why)`, `("estop", Identity, source, params)` to be recorded.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import json
import logging
import os
import pickle
import signal
import socket
import ssl
import time
from collections import defaultdict
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any

from app.door._proxy import Downstream, Limits, Request, Tally

log = logging.getLogger("emma.door")

ESTOP_ANSWER_TIMEOUT_S = 0.5
"""No latched state in this long (the controller restarting): the answer says so."""
STALE_S = 0.5
"""A board whose state has not changed for this long is not the arm's state now (the
controller is lost, hung or restarting): the door does not give it as current."""
PROBLEM_SLUGS = {
    400: "bad-request",
    401: "sign-in-required",
    403: "request-refused",
    408: "request-timeout",
    413: "body-too-large",
    431: "head-too-large",
    502: "bad-gateway",
    503: "unavailable",
}
DOOR_PRIORITY = -10
"""The door's nice where allowed (root): ahead of the web tier (-5) and other programs."""


@dataclass(frozen=True)
class DoorConfig:
    """What the door is started with."""

    host: str
    port: int
    upstream_path: str
    """The web tier's Unix socket (in a folder only the station's user may enter)."""
    estop_address: bytes
    settings: Any
    """The station's `app.settings.Settings` (Host rules, TLS, the data folder)."""
    board_memory: Any
    """The controller's state board (`app.control.board.StateBoard.memory`)."""
    active_table: str
    limits: Limits = field(default_factory=Limits)


@dataclass
class _Waiter:
    down: Downstream
    request: Request
    sent_at: float
    done: bool = False


class Door:
    """The door's state: connections by client, the e-stop lane, the web tier's pipe."""

    def __init__(self, config: DoorConfig, conn: Connection) -> None:
        from app.access.store import AccessStore
        from app.access.web import Gate
        from app.control.board import StateBoard
        from app.control.messages import EstopRequest

        self.config = config
        self.conn = conn
        self.limits = config.limits
        self.upstream_path = config.upstream_path
        settings = config.settings
        self.scheme = b"https" if settings.tls else b"http"
        self.gate = Gate(settings, AccessStore(settings.store_path))
        self.board = StateBoard(config.board_memory)
        self.active_table = config.active_table
        self.estop_buttons: set[str] = set()
        self.stats = Tally()
        self.by_client: dict[str, int] = defaultdict(int)
        self.connections = 0
        self.waiters: list[_Waiter] = []
        self._estop_request = EstopRequest
        self.estop_socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        # Bound, so that the controller acknowledges each stop once it is latched.
        self.estop_socket.bind(f"\0emma-door-{os.getpid()}-{time.monotonic_ns()}".encode())
        self.estop_socket.setblocking(False)
        self.loop = asyncio.get_running_loop()
        self.stopping = asyncio.Event()
        self._warm()

    def _warm(self) -> None:
        """Import and run once, before the first stop, what an e-stop's answer runs."""
        from app.api.convert import state_body

        self._state_body = state_body
        self._state_key: tuple[int, float, str] | None = None
        self._state_json = b""
        self._board_seq = -1
        self._board_changed = time.monotonic()
        state = self._latest_state()
        if state is not None:
            state_body(state, active_table=self.active_table).model_dump_json()

    # ------------------------------------------------------------------ connections

    def connected(self, down: Downstream) -> bool:
        """Count a new connection; False when it is over a limit (it may still stop)."""
        self.connections += 1
        self.by_client[down.client] += 1
        return (
            self.connections <= self.limits.total
            and self.by_client[down.client] <= self.limits.per_client
        )

    def disconnected(self, down: Downstream) -> None:
        self.connections -= 1
        self.by_client[down.client] -= 1
        if self.by_client[down.client] <= 0:
            del self.by_client[down.client]

    def judge(self, request: Request, *, over_limit: bool) -> tuple[int, str] | None:
        """Why the door refuses `request` at once (status, words), or None."""
        if request.count(b"host") != 1:
            return 400, "a request needs exactly one Host header"
        host = (request.header(b"host") or b"").decode("latin-1")
        if not self.gate.host_allowed(host):
            return 403, (
                f"Host {host!r} is not one this station answers to (allowed: "
                f"{', '.join(sorted(self.gate.allowed_hosts))}; add it with --allowed-hosts)"
            )
        if over_limit and not request.local:
            self.stats["over_limit"] += 1
            return 503, "too many connections from this address: close some and try again"
        return None

    def problem(
        self, status: int, why: str, *, slug: str | None = None, title: str | None = None
    ) -> tuple[bytes, list[bytes]]:
        """An RFC 9457 problem body and its headers (as the web tier writes them)."""
        slug = slug or PROBLEM_SLUGS.get(status, "refused")
        problem = {
            "type": f"urn:emma:problem:{slug}",
            "title": title or slug.replace("-", " ").capitalize(),
            "status": status,
            "detail": why,
        }
        body = json.dumps(problem).encode()
        headers = [b"content-type: application/problem+json\r\n"]
        if status == 503:
            headers.append(b"retry-after: 1\r\n")
        return body, headers

    # ------------------------------------------------------------------ the e-stop lane

    def estop(self, down: Downstream, request: Request) -> None:
        """`POST /api/v1/estop`: the datagram now, the answer once the stop is latched."""
        from app.access.roles import ANONYMOUS, Identity

        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in request.headers}
        identity: Identity
        try:
            identity = self.gate.identify(headers)
        except Exception:  # a damaged store never delays or refuses a stop
            identity = ANONYMOUS
        by = identity.user or "someone not signed in"
        self._send_estop("REST API", by)
        waiter = _Waiter(down, request, time.monotonic())
        self.waiters.append(waiter)
        self.loop.call_later(ESTOP_ANSWER_TIMEOUT_S, self._answer, waiter, True)
        self.stats["estops"] += 1
        self._tell(("estop", identity, "rest", {"reason": "REST API"}))

    def _send_estop(self, reason: str, by: str) -> None:
        data = self._estop_request(reason, by).encode()
        try:
            self.estop_socket.sendto(data, self.config.estop_address)
        except OSError as error:
            # No controller listens (lost, restarting): it comes back latched anyway.
            log.warning("e-stop datagram not delivered: %s", error)

    def on_ack(self) -> None:
        """The controller latched a stop: answer everyone waiting."""
        while True:
            try:
                self.estop_socket.recv(1024)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
        for waiter in list(self.waiters):
            self._answer(waiter, False)

    def _answer(self, waiter: _Waiter, late: bool) -> None:
        if waiter.done:
            return
        state = self._latest_state()
        if late and (state is None or not state.estopped or self.stale_s()):
            waiter.done = True
            with contextlib.suppress(ValueError):
                self.waiters.remove(waiter)
            body, extra = self.problem(
                503,
                "the e-stop was sent, but the controller publishes no state (lost or "
                "restarting): a controller that comes back comes back latched",
                slug="controller-unavailable",
                title="Controller unavailable",
            )
            waiter.down.answer(waiter.request, 503, body, extra)
            return
        if state is None or not state.estopped:
            # The ack came before its state reached the board: look again shortly.
            self.loop.call_later(0.001, self._answer, waiter, False)
            return
        waiter.done = True
        with contextlib.suppress(ValueError):
            self.waiters.remove(waiter)
        body = self._state_body(state, active_table=self.active_table).model_dump_json().encode()
        waiter.down.answer(waiter.request, 200, body, [b"content-type: application/json\r\n"])

    def _latest_state(self) -> Any:
        _, data = self.board.latest()
        return None if data is None else pickle.loads(data)

    def watch_board(self) -> None:
        """Note when the board last changed (every 0.1 s, from the door's loop)."""
        seq = self.board.sequence
        if seq != self._board_seq:
            self._board_seq, self._board_changed = seq, time.monotonic()
        self.loop.call_later(0.1, self.watch_board)

    def stale_s(self) -> float:
        """How long the board has shown no new state (0 while the controller ticks)."""
        silent = time.monotonic() - self._board_changed
        return silent if silent > STALE_S else 0.0

    # ------------------------------------------------------------------ the state lane

    def state(self, down: Downstream, request: Request) -> None:
        """`GET /api/v1/state` for a signed-in viewer or higher, from the state board: it
        answers however busy the web tier is (the same JSON as the web tier's)."""
        from app.access.roles import refusal

        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in request.headers}
        try:
            identity = self.gate.identify(headers)
        except Exception as error:
            body, extra = self.problem(503, f"the station's store cannot be read: {error}")
            down.answer(request, 503, body, extra)
            return
        why = refusal(identity, "watch")
        if why is not None:
            status = 401 if not identity.signed_in else 403
            slug, title = (
                ("sign-in-required", "Sign-in required")
                if status == 401
                else ("access-denied", "Access denied")
            )
            body, extra = self.problem(status, why, slug=slug, title=title)
            if status == 401:
                extra.append(b'www-authenticate: Bearer realm="emma"\r\n')
            down.answer(request, status, body, extra)
            return
        state = self._latest_state()
        stale = self.stale_s()
        if state is None or stale:
            why = (
                "the controller is starting: no state yet"
                if state is None
                else f"the controller has published no state for {stale:.1f} s (lost, hung "
                f"or restarting); its last one (tick {state.tick}) is not the arm's now"
            )
            body, extra = self.problem(503, why, slug="controller-unavailable",
                                       title="Controller unavailable")  # fmt: skip
            down.answer(request, 503, body, extra)
            return
        key = (state.tick, state.time_s, self.active_table)
        if key != self._state_key:
            self._state_key = key
            self._state_json = (
                self._state_body(state, active_table=self.active_table).model_dump_json().encode()
            )
        self.stats["state_reads"] += 1
        down.answer(request, 200, self._state_json, [b"content-type: application/json\r\n"])

    def ui_inspector(self, request: Request, client: str) -> Any:
        """What reads a browser's websocket messages (the UI's e-stop button), or None
        for a websocket that is not the UI's."""
        if request.path != b"/":
            return None
        from app.door._ui import EstopButtonWatch

        return EstopButtonWatch(self, request, client)

    # ------------------------------------------------------------------ the web tier

    def _tell(self, message: tuple[Any, ...]) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.conn.send(message)

    def on_message(self) -> None:
        try:
            while self.conn.poll():
                message = self.conn.recv()
                kind = message[0]
                if kind == "table":
                    self.active_table = str(message[1])
                elif kind == "estop-button":
                    _, uuid, add = message
                    (self.estop_buttons.add if add else self.estop_buttons.discard)(uuid)
                elif kind == "stop":
                    self.stopping.set()
        except (EOFError, OSError):
            self.stopping.set()  # the web tier is gone: so is its door


def _ssl_context(settings: Any) -> ssl.SSLContext | None:
    if not settings.tls:
        return None
    context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    context.minimum_version = ssl.TLSVersion.TLSv1_2
    context.load_cert_chain(str(settings.tls_cert), str(settings.tls_key))
    return context


async def _serve(config: DoorConfig, conn: Connection) -> None:
    loop = asyncio.get_running_loop()
    door = Door(config, conn)
    loop.add_reader(door.estop_socket.fileno(), door.on_ack)
    loop.add_reader(conn.fileno(), door.on_message)
    door.watch_board()
    try:
        context = _ssl_context(config.settings)
        tls: dict[str, Any] = (
            {} if context is None
            else {"ssl": context, "ssl_handshake_timeout": config.limits.head_timeout_s}
        )  # fmt: skip
        server = await loop.create_server(
            lambda: Downstream(door),
            host=config.host,
            port=config.port,
            backlog=1024,
            reuse_address=True,
            **tls,
        )
    except (OSError, ssl.SSLError, ValueError) as error:
        door._tell(("failed", f"{type(error).__name__}: {error}"))
        return
    port = server.sockets[0].getsockname()[1]
    # What exists now (modules, the warmed answer) is left out of every later collection:
    # a full collection of this heap would hold a stop's answer for tens of milliseconds.
    gc.collect()
    gc.freeze()
    door._tell(("ready", port))
    async with server:
        await door.stopping.wait()
        server.close()


def run_door(config: DoorConfig, conn: Connection) -> None:
    """The door process's main function."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the web tier's to handle
    logging.basicConfig(level=logging.INFO, format="emma door: %(message)s")
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, 0, DOOR_PRIORITY)
    try:
        import uvloop

        uvloop.run(_serve(config, conn))
    except ImportError:
        asyncio.run(_serve(config, conn))


__all__ = ["DoorConfig", "run_door"]
