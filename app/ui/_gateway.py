"""The 3-D UI on the station's one port: the page at `/`, its websocket proxied to viser;
and the replays of the flight recordings at `/replay/<name>`, each proxied to its own
process (`app.replays`).

    GET /               the viser client page, for a signed-in user (else a redirect to
                        /login)
    WS  /               the page's websocket: signed in, same origin (the middleware
                        checked), then a one-time ticket (`Admission`) and a connection to
                        viser's loopback port; messages are passed both ways unchanged
    GET /replay/<name>  the same page, titled as a replay, once the replay of recording
                        <name> runs (an engineer's: else a page that says why not)
    WS  /replay/<name>  its websocket: the same checks, then a connection to that replay's
                        loopback port with its key, messages passed unchanged; closed
                        within a second of its sender's right to read recordings going

A browser without a session never reaches viser: its upgrade is refused (403) before any
scene message. The UI is not up until the kernels are compiled: meanwhile `/` says so.
A replay is a separate program with no command path (`app.replay`): its page commands
nothing.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
import logging
from collections.abc import Coroutine
from pathlib import Path
from typing import Any
from urllib.parse import quote

import anyio.to_thread
import viser
import websockets
import websockets.asyncio.client
from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.access.roles import Identity, allowed, require
from app.access.web import identity_of
from app.api.deps import get_recording
from app.errors import ReplayStartError, StationError, TooManyReplaysError
from app.replays import Replay
from app.ui._admission import PAGE_PARAMETER, PAGE_TOKEN, RIGHTS_CLOSE_CODE, TICKET_HEADER
from app.ui._connections import REPLAY_KEY_HEADER
from app.ui._recordings import REPLAY_PREFIX, replay_url

log = logging.getLogger(__name__)

router = APIRouter(include_in_schema=False)

VISER_PAGE = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
"""viser's built client: one self-contained page (no external URLs)."""


@router.get("/")
async def ui_page(request: Request) -> Response:
    if not identity_of(request).signed_in:
        return RedirectResponse("/login?next=/", status_code=303)
    if getattr(request.app.state, "ui", None) is None:
        return HTMLResponse(
            "<!doctype html><meta http-equiv='refresh' content='2'><title>EMMA station</title>"
            "<p>The station is starting (compiling kernels on a first start)…</p>",
            status_code=503,
            headers={"Retry-After": "2", "Cache-Control": "no-store"},
        )
    return HTMLResponse(_page(), headers={"Cache-Control": "no-store"})


@router.websocket("/")
async def ui_socket(websocket: WebSocket) -> None:
    identity = identity_of(websocket)
    ui = getattr(websocket.app.state, "ui", None)
    if not identity.signed_in or ui is None:
        # Refused before the upgrade: the browser gets a 403 and no scene message.
        await websocket.close(code=1008 if ui is not None else 1013)
        return
    offered = websocket.scope.get("subprotocols") or []
    protocol = next((p for p in offered if p.startswith("viser-v")), None)
    page = websocket.query_params.get(PAGE_PARAMETER)
    if page is not None and not PAGE_TOKEN.fullmatch(page):
        page = None  # not a token the page made: the page simply has no jog pad channel
    try:
        upstream = await websockets.asyncio.client.connect(
            f"ws://127.0.0.1:{ui.port}",
            subprotocols=[protocol] if protocol else None,
            additional_headers={TICKET_HEADER: ui.admission.issue(identity, page)},
            max_size=None,
            compression=None,
            open_timeout=10,
        )
    except (OSError, websockets.WebSocketException) as error:
        log.warning("the UI's viser server did not take a connection: %s", error)
        await websocket.close(code=1011)
        return
    await websocket.accept(subprotocol=protocol)
    ui.lag.watch(asyncio.get_running_loop())  # it carries the pages' messages too
    await _pump(websocket, upstream)


RIGHTS_PERIOD_S = 1.0
"""How often a replay's websocket checks its sender's sign-in again."""


@router.get(REPLAY_PREFIX + "{name:path}")
async def replay_page(request: Request, name: str) -> Response:
    identity = identity_of(request)
    if not identity.signed_in:
        return RedirectResponse(f"/login?next={quote(replay_url(name), safe='')}", 303)
    station = request.app.state.station
    try:
        path = _recording(station, identity, name)
        await anyio.to_thread.run_sync(_open_replay, station, identity, path)
    except StationError as error:
        return _refusal_page(error)
    return HTMLResponse(_replay_page(path.name), headers={"Cache-Control": "no-store"})


@router.websocket(REPLAY_PREFIX + "{name:path}")
async def replay_socket(websocket: WebSocket, name: str) -> None:
    # The middleware refused a foreign Origin (and a cookie without one) already.
    identity = identity_of(websocket)
    station = websocket.app.state.station
    try:
        path = _recording(station, identity, name)
        replay = await anyio.to_thread.run_sync(_open_replay, station, identity, path)
    except StationError as error:
        # Refused before the upgrade: the browser gets a 403 and no scene message.
        busy = isinstance(error, TooManyReplaysError | ReplayStartError)
        await websocket.close(code=1013 if busy else 1008, reason=_close_reason(str(error)))
        return
    offered = websocket.scope.get("subprotocols") or []
    protocol = next((p for p in offered if p.startswith("viser-v")), None)
    try:
        upstream = await websockets.asyncio.client.connect(
            f"ws://127.0.0.1:{replay.port}",
            subprotocols=[protocol] if protocol else None,
            additional_headers={REPLAY_KEY_HEADER: replay.key},
            max_size=None,
            compression=None,
            open_timeout=10,
        )
    except (OSError, websockets.WebSocketException) as error:
        log.warning("the replay of %s did not take a connection: %s", path.name, error)
        await websocket.close(code=1011)
        return
    await websocket.accept(subprotocol=protocol)
    with station.replays.using(replay):
        await _pump(websocket, upstream, until=_rights_gone(station, identity))


def _recording(station: Any, identity: Identity, name: str) -> Path:
    """The recording `name` for `identity`: `SignInRequiredError` or `AccessDeniedError`
    unless they may read recordings, then as the REST route finds it (422 for a name that
    is not a recording's, 404 for one not in the folder)."""
    require(identity, "recordings")
    return get_recording(station, name)


def _open_replay(station: Any, identity: Identity, path: Path) -> Replay:
    """The replay of `path` for this browser session (or token), started if need be."""
    return station.replays.open(identity.key(), path, user=identity.user or "someone")


async def _rights_gone(station: Any, identity: Identity) -> str:
    """Return, saying why, once `identity` may read recordings no longer (or the station
    stops)."""
    while not station.closing.is_set():
        await asyncio.sleep(RIGHTS_PERIOD_S)
        identity, changed = station.gate.recheck(identity)
        if changed is not None and not allowed(identity, "recordings"):
            return changed
    return "the station is stopping"


def _close_reason(text: str) -> str:
    """`text` cut to what a websocket's close frame carries (123 bytes of UTF-8)."""
    return text.encode()[:120].decode(errors="ignore")


def _refusal_page(error: StationError) -> HTMLResponse:
    """A page that says why the replay does not open (the error's status and words)."""
    title = html.escape(error.title)
    return HTMLResponse(
        f"<!doctype html><meta charset='utf-8'><title>{title} — EMMA station</title>"
        f"<h1>{title}</h1><p>{html.escape(str(error).rstrip('.'))}.</p>"
        "<p><a href='/'>Back to the station</a></p>",
        status_code=error.status,
        headers={**error.headers, "Cache-Control": "no-store"},
    )


async def _pump(
    browser: WebSocket, upstream: Any, *, until: Coroutine[Any, Any, str] | None = None
) -> None:
    """Pass messages both ways until either side closes, then close the other; or until
    `until` returns (why): both are closed then, the browser told why."""

    async def up() -> None:
        while True:
            message = await browser.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))

    async def down() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await browser.send_bytes(data)
            else:
                await browser.send_text(data)

    tasks: list[asyncio.Task[Any]] = [asyncio.create_task(up()), asyncio.create_task(down())]
    if until is not None:
        tasks.append(asyncio.create_task(until))
    why: str | None = None
    try:
        done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        if len(tasks) > 2 and tasks[2] in done:
            why = tasks[2].result()
    finally:
        for task in tasks:
            task.cancel()
        await upstream.close()
        with contextlib.suppress(Exception):
            if why is None:
                await browser.close()
            else:
                await browser.close(code=RIGHTS_CLOSE_CODE, reason=_close_reason(why))
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task


_PAGE: str | None = None

SIGNED_OUT_WATCH = """<script>
// EMMA station: a page whose sign-in has gone (signed out, expired, user removed) goes to
// the login page as soon as its connection closes, instead of reconnecting for ever; a
// replay's page whose user may no longer read recordings reloads (and says why not).
// The page also makes up a token of its own (EMMA_PAGE) and names it on viser's websocket,
// so that its jog pad's websocket can say which page (and which holder of control) it is.
(() => {
  const Native = window.WebSocket;
  const bytes = new Uint8Array(16);
  window.crypto.getRandomValues(bytes);
  window.EMMA_PAGE = Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
  const check = async () => {
    try {
      const me = await (await fetch("/api/v1/me", {credentials: "same-origin"})).json();
      const here = window.location.pathname;
      if (me.user === null) {
        window.location.href = "/login?next=" + encodeURIComponent(here);
      } else if (here.startsWith("/replay/") && !me.allowed.includes("recordings")) {
        window.location.reload();
      }
    } catch (error) {}
  };
  class Watched extends Native {
    constructor(...args) {
      super(...args);
      this.addEventListener("close", check);
    }
  }
  // viser's client opens its websocket in a worker, handed the address in a "set_server"
  // message: the page's token goes along as a query parameter of it.
  const post = Worker.prototype.postMessage;
  Worker.prototype.postMessage = function (data, ...rest) {
    if (data && data.type === "set_server" && typeof data.server === "string") {
      try {
        const u = new URL(data.server, window.location.href);
        if (u.host === window.location.host && u.pathname === "/") {
          u.searchParams.set("emma_page", window.EMMA_PAGE);
          data = {...data, server: u.toString()};
        }
      } catch (error) {}
    }
    return post.call(this, data, ...rest);
  };
  window.WebSocket = Watched;
})();
</script>"""
"""Runs before viser's own script (the page's first)."""

JOG_PAD = '<script src="/static/jogpad.js" defer></script>'
"""The jog pad (`static/jogpad.js`): servo jogging with the keyboard, a gamepad and
on-screen buttons, over `/api/v1/servo?page=<EMMA_PAGE>`; only on the live page."""


def _page() -> str:
    global _PAGE
    if _PAGE is None:
        page = VISER_PAGE.read_text(encoding="utf-8")
        at = page.find("<script")
        _PAGE = page[:at] + SIGNED_OUT_WATCH + JOG_PAD + page[at:] if at >= 0 else page
    return _PAGE


VISER_TITLE = "<title>Viser</title>"


def _replay_page(name: str) -> str:
    """The page of recording `name`'s replay: the UI's, its title saying it is a replay."""
    title = f"<title>REPLAY (not live): {html.escape(name)} — EMMA station</title>"
    return _page().replace(VISER_TITLE, title, 1)
