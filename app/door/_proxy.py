"""The door's HTTP: every connection to the station's port, read, judged and passed on.

`Downstream` is one client connection. It parses each request's head (httptools, C) and

- answers at once what the door answers itself: the e-stop (`POST /api/v1/estop`, handed
  to `Door.estop`), and the refusals that need no web tier (a head too large, a second
  Host header, a Host that is not a host, too many connections from one address);
- otherwise sends the request on to the web tier over its private Unix socket (one
  upstream connection per client connection, opened when first needed), the head written
  again from what was parsed (hop-by-hop headers dropped, `X-Forwarded-For` and
  `X-Forwarded-Proto` set by the door alone), the body streamed as it comes;
- passes the web tier's answer back unchanged, reading only where it ends;
- after a websocket upgrade (101), tunnels both ways, reading the client's frames for size
  (`ClientFrames`) and for the e-stop button (`Door.inspect_ui_message`).

Requests on a connection are served one after another (a pipelined request waits in
order). Time limits: the head within `head_timeout_s` of its first byte (or of the
connection), the body within `body_timeout_s` of the head, and an idle keep-alive
connection closed after `idle_timeout_s`: a slow or idle client holds a file descriptor
for seconds, never the web tier.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import httptools

from app.door._websocket import ClientFrames, MessageTooBigError

if TYPE_CHECKING:
    from app.door.process import Door

log = logging.getLogger("emma.door")

ESTOP_PATH = b"/api/v1/estop"
STATE_PATH = b"/api/v1/state"
HOP_BY_HOP = frozenset(
    {
        b"connection",
        b"keep-alive",
        b"proxy-connection",
        b"te",
        b"trailer",
        b"upgrade",
        b"expect",
        b"x-forwarded-for",
        b"x-forwarded-proto",
        b"x-forwarded-host",
        b"forwarded",
        b"x-real-ip",
        # No websocket compression: the door reads the browser's messages (viser's own are
        # compressed already, zstd, and a browser's are a few hundred bytes).
        b"sec-websocket-extensions",
    }
)
"""Headers a client may not send on through the door (the door sets its own)."""
MAX_HEAD_BYTES = 64 * 1024
MAX_HEADERS = 100
ESTOP_BODY_LIMIT = 64 * 1024


@dataclass
class Limits:
    """The door's limits (seconds, bytes, counts)."""

    head_timeout_s: float = 10.0
    body_timeout_s: float = 30.0
    idle_timeout_s: float = 5.0
    per_client: int = 256
    total: int = 2048
    ws_message_bytes: int = 1024 * 1024


@dataclass
class Request:
    """One request as parsed."""

    method: bytes = b""
    url: bytes = b""
    headers: list[tuple[bytes, bytes]] = field(default_factory=list)
    size: int = 0
    keep_alive: bool = True
    upgrade: bool = False
    chunked: bool = False
    local: str | None = None
    """Answered by the door itself: "estop" or "state" (a body is read and dropped)."""
    body: deque[bytes] = field(default_factory=deque)
    head_done: bool = False
    complete: bool = False
    refusal: tuple[int, str] | None = None

    def header(self, name: bytes) -> bytes | None:
        for key, value in self.headers:
            if key == name:
                return value
        return None

    def count(self, name: bytes) -> int:
        return sum(1 for key, _ in self.headers if key == name)

    @property
    def path(self) -> bytes:
        return self.url.split(b"?", 1)[0]


class Downstream(asyncio.Protocol):
    """One client connection (see the module's docstring)."""

    def __init__(self, door: Door) -> None:
        self.door = door
        self.limits: Limits = door.limits
        self.transport: asyncio.Transport | None = None
        self.client = "unknown"
        self.parser = httptools.HttpRequestParser(self)
        self.requests: deque[Request] = deque()
        self.parsing: Request | None = None
        self.upstream: Upstream | None = None
        self.connecting = False
        self.tunnel = False
        self.frames: ClientFrames | None = None
        self.closed = False
        self.over_limit = False
        self.timer: asyncio.TimerHandle | None = None
        self.paused = False
        self.early = b""
        self.loop = asyncio.get_running_loop()

    # ------------------------------------------------------------------ connection

    def connection_made(self, transport: Any) -> None:
        self.transport = transport
        peer = transport.get_extra_info("peername")
        self.client = str(peer[0]) if isinstance(peer, tuple) and peer else "local"
        self.over_limit = not self.door.connected(self)
        self._arm(self.limits.head_timeout_s, "no request head")

    def connection_lost(self, exc: Exception | None) -> None:
        self.closed = True
        self._disarm()
        self.door.disconnected(self)
        if self.upstream is not None:
            self.upstream.close()

    def close(self) -> None:
        if not self.closed and self.transport is not None:
            self.closed = True
            self.transport.close()

    def _arm(self, seconds: float, why: str) -> None:
        self._disarm()
        self.timer = self.loop.call_later(seconds, self._expired, why)

    def _disarm(self) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.timer = None

    def _expired(self, why: str) -> None:
        self.timer = None
        if self.tunnel or self.closed:
            return
        if why == "idle":
            self.door.stats["idle_closed"] += 1
            self.close()
            return
        # A request that never came whole: a slow client (or one that left).
        self.door.stats["timed_out"] += 1
        self._write_error(408, f"request timeout: {why}", close=True)

    # flow control: a client that reads slowly holds back the web tier's answer, not memory

    def pause_writing(self) -> None:
        if self.upstream is not None and self.upstream.transport is not None:
            self.upstream.transport.pause_reading()

    def resume_writing(self) -> None:
        if self.upstream is not None and self.upstream.transport is not None:
            self.upstream.transport.resume_reading()

    # ------------------------------------------------------------------ bytes in

    def data_received(self, data: bytes) -> None:
        if self.closed:
            return
        if self.tunnel:
            self._tunnel_in(data)
            return
        try:
            self.parser.feed_data(data)
        except httptools.HttpParserUpgrade as upgrade:
            offset = int(upgrade.args[0])
            rest = data[offset:]
            if rest:  # the client spoke before the server's 101: keep it for the tunnel
                self.early += rest
        except httptools.HttpParserError as error:
            self._write_error(400, f"malformed request: {error}", close=True)
            return
        self._pump()

    def _tunnel_in(self, data: bytes) -> None:
        if self.frames is not None:
            try:
                self.frames.feed(data)
            except MessageTooBigError as error:
                self.door.stats["ws_too_big"] += 1
                log.warning("closing a websocket from %s: %s", self.client, error)
                self.close()
                return
        if self.upstream is not None:
            self.upstream.write(data)

    # parser callbacks

    def on_message_begin(self) -> None:
        self.parsing = Request()
        self.requests.append(self.parsing)
        self._arm(self.limits.head_timeout_s, "the request head came too slowly")

    def on_url(self, url: bytes) -> None:
        request = self.parsing
        assert request is not None
        request.url += url
        request.size += len(url)
        if request.size > MAX_HEAD_BYTES:
            request.refusal = (431, "the request head is too large")

    def on_header(self, name: bytes, value: bytes) -> None:
        request = self.parsing
        assert request is not None
        request.size += len(name) + len(value) + 4
        if request.size > MAX_HEAD_BYTES or len(request.headers) >= MAX_HEADERS:
            request.refusal = (431, "the request head is too large")
            return
        request.headers.append((name.lower(), value.strip(b" \t")))

    def on_headers_complete(self) -> None:
        request = self.parsing
        assert request is not None
        parser = self.parser
        request.head_done = True
        request.method = parser.get_method()
        request.keep_alive = bool(parser.should_keep_alive())
        request.chunked = b"chunked" in (request.header(b"transfer-encoding") or b"").lower()
        upgrade = (request.header(b"upgrade") or b"").lower()
        request.upgrade = bool(parser.should_upgrade()) and upgrade == b"websocket"
        path = request.path.rstrip(b"/")
        if request.method == b"POST" and path == ESTOP_PATH:
            request.local = "estop"
        elif request.method == b"GET" and path == STATE_PATH:
            request.local = "state"
        if request.refusal is None:
            request.refusal = self.door.judge(request, over_limit=self.over_limit)
        self._arm(self.limits.body_timeout_s, "the request body came too slowly")
        if request.local == "estop" and request.refusal is None:
            # The stop goes out now, whatever waits before it on this connection.
            self.door.estop(self, request)

    def on_body(self, body: bytes) -> None:
        request = self.parsing
        assert request is not None
        if request.local or request.refusal is not None:
            request.size += len(body)
            if request.local and request.size > ESTOP_BODY_LIMIT + MAX_HEAD_BYTES:
                request.refusal = request.refusal or (413, "this route takes no body")
            return
        request.body.append(body)
        if sum(len(b) for b in request.body) > 1024 * 1024 and not self.paused:
            self.paused = True  # the web tier reads slower than the client sends
            assert self.transport is not None
            self.transport.pause_reading()

    def on_message_complete(self) -> None:
        request = self.parsing
        assert request is not None
        request.complete = True
        self.parsing = None
        # Whole: its body timer stops, even while an earlier answer is still going out (a
        # pipelined request's timer ran on and cut its own slow answer with a 408).
        self._disarm()
        if request.local == "state" and request.refusal is None:
            self.door.state(self, request)

    # ------------------------------------------------------------------ passing on

    def _pump(self) -> None:
        """Move the active request along: refuse it, answer it, or stream it upstream."""
        while self.requests and not self.closed:
            request = self.requests[0]
            if not request.head_done:
                return  # nothing goes on before its whole head has come (and been judged)
            if request.refusal is not None:
                status, why = request.refusal
                self._write_error(status, why, close=True)
                return
            if request.local:
                return  # the door's own answer comes from `answer`
            if self.upstream is None:
                if not self.connecting:
                    self.connecting = True
                    self.loop.create_task(self._connect())
                return
            self.upstream.send(request)
            if self.paused and not request.body:
                self.paused = False
                assert self.transport is not None
                self.transport.resume_reading()
            return

    async def _connect(self) -> None:
        try:
            _, upstream = await self.loop.create_unix_connection(
                lambda: Upstream(self), self.door.upstream_path
            )
        except OSError:
            self.connecting = False
            self._write_error(503, "the station is starting or its web tier is down", close=True)
            return
        self.connecting = False
        if self.closed:
            upstream.close()
            return
        self.upstream = upstream
        self._pump()

    def answer(self, request: Request, status: int, body: bytes, headers: list[bytes]) -> None:
        """The door's own answer to `request` (in its turn on the connection)."""
        if self.closed:
            return
        if self.requests and self.requests[0] is not request:
            # An earlier request's answer is still on its way: this one waits its turn.
            self.loop.call_later(0.001, self.answer, request, status, body, headers)
            return
        close = not request.keep_alive or not request.complete
        self._write(status, body, headers, close=close)
        if self.requests:
            self.requests.popleft()
        if close:
            self.close()
            return
        self._next()

    def response_done(self, close: bool) -> None:
        """The web tier finished answering the active request. An answer that came before
        the request's whole body (a 405 or a 401 needs none of it) ends the connection: the
        rest of the body would otherwise reach the web tier as the next request's bytes."""
        request = self.requests.popleft() if self.requests else None
        early = request is not None and not request.complete
        if close or early or (request is not None and not request.keep_alive):
            self.close()
            return
        self._next()

    def _next(self) -> None:
        if self.requests:
            request = self.requests[0]
            if not request.complete:
                self._arm(self.limits.body_timeout_s, "the request came too slowly")
            self._pump()
        else:
            self._arm(self.limits.idle_timeout_s, "idle")

    def upgraded(self) -> None:
        """The web tier said 101: from now on both ways are a tunnel."""
        self.tunnel = True
        self._disarm()
        request = self.requests.popleft() if self.requests else None
        self.frames = ClientFrames(
            self.limits.ws_message_bytes,
            None if request is None else self.door.ui_inspector(request, self.client),
        )
        early, self.early = self.early, b""
        if early:
            self._tunnel_in(early)

    # ------------------------------------------------------------------ bytes out

    def write(self, data: bytes) -> None:
        if not self.closed and self.transport is not None:
            self.transport.write(data)

    def _write(self, status: int, body: bytes, headers: list[bytes], *, close: bool) -> None:
        head = [f"HTTP/1.1 {status} {_REASONS.get(status, 'Status')}\r\n".encode()]
        head += headers
        head.append(f"content-length: {len(body)}\r\n".encode())
        if close:
            head.append(b"connection: close\r\n")
        head.append(b"\r\n")
        self.write(b"".join(head) + body)

    def _write_error(self, status: int, why: str, *, close: bool) -> None:
        body, headers = self.door.problem(status, why)
        self._write(status, body, headers, close=close)
        if close:
            self.close()


class Upstream(asyncio.Protocol):
    """The door's connection to the web tier for one client connection."""

    def __init__(self, downstream: Downstream) -> None:
        self.down = downstream
        self.transport: asyncio.Transport | None = None
        self.parser = httptools.HttpResponseParser(self)
        self.sending: Request | None = None
        self.tunnel = False
        self.head_only = False
        self.close_after = False
        self.started = False

    def connection_made(self, transport: Any) -> None:
        self.transport = transport

    def connection_lost(self, exc: Exception | None) -> None:
        down = self.down
        if down.upstream is self:
            down.upstream = None
        if self.tunnel or self.started:
            down.close()  # an answer cut short (or a websocket ended): end the client's too
        elif self.sending is not None:
            down._write_error(502, "the web tier closed the connection", close=True)

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()

    def write(self, data: bytes) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self.transport.write(data)

    def send(self, request: Request) -> None:
        """Send (the rest of) `request`: its head once, then its body as it comes."""
        if self.sending is not request:
            self.sending = request
            self.started = False
            self.head_only = request.method == b"HEAD"
            self.write(self._head(request))
        while request.body:
            chunk = request.body.popleft()
            if request.chunked:
                self.write(b"%x\r\n%s\r\n" % (len(chunk), chunk))
            else:
                self.write(chunk)
        if request.complete and request.chunked and not getattr(request, "ended", False):
            request.ended = True  # type: ignore[attr-defined]
            self.write(b"0\r\n\r\n")

    def _head(self, request: Request) -> bytes:
        lines = [request.method + b" " + request.url + b" HTTP/1.1\r\n"]
        for name, value in request.headers:
            if name not in HOP_BY_HOP:
                lines.append(name + b": " + value + b"\r\n")
        if request.upgrade:
            lines.append(b"connection: upgrade\r\nupgrade: websocket\r\n")
        lines.append(b"x-forwarded-for: " + self.down.client.encode() + b"\r\n")
        lines.append(b"x-forwarded-proto: " + self.down.door.scheme + b"\r\n\r\n")
        return b"".join(lines)

    def data_received(self, data: bytes) -> None:
        down = self.down
        if self.tunnel:
            down.write(data)
            return
        self.started = True
        try:
            self.parser.feed_data(data)
        except httptools.HttpParserUpgrade as upgrade:
            offset = int(upgrade.args[0])
            down.write(data[:offset])
            self.tunnel = True
            down.upgraded()
            if data[offset:]:
                down.write(data[offset:])
            return
        except httptools.HttpParserError:
            down.write(data)
            down.close()
            return
        down.write(data)
        if getattr(self, "_done", False):
            self._done = False
            self.sending = None
            self.started = False
            down.response_done(self.close_after)

    # parser callbacks

    def on_header(self, name: bytes, value: bytes) -> None:
        if name.lower() == b"connection" and b"close" in value.lower():
            self.close_after = True

    def on_headers_complete(self) -> None:
        if self.head_only:
            self._finish()

    def on_message_complete(self) -> None:
        if not self.head_only:
            self._finish()

    def _finish(self) -> None:
        if self.parser.get_status_code() == 101:
            return  # the upgrade: handled by the HttpParserUpgrade that follows
        self._done = True
        if self.head_only:
            self.parser = httptools.HttpResponseParser(self)


_REASONS = {
    200: "OK",
    400: "Bad Request",
    403: "Forbidden",
    408: "Request Timeout",
    413: "Content Too Large",
    429: "Too Many Requests",
    431: "Request Header Fields Too Large",
    502: "Bad Gateway",
    503: "Service Unavailable",
}


@dataclass
class Tally:
    """What the door did, for `/health` and the benchmark."""

    counts: dict[str, int] = field(default_factory=dict)

    def __getitem__(self, key: str) -> int:
        return self.counts.get(key, 0)

    def __setitem__(self, key: str, value: int) -> None:
        self.counts[key] = value


def suppress_closed() -> contextlib.AbstractContextManager[None]:
    return contextlib.suppress(ConnectionError, RuntimeError)


Hook = Callable[[int, bytes], None]
