"""The 3-D UI on the station's one port: the page at `/`, its websocket proxied to viser.

    GET /      the viser client page, for a signed-in user (else a redirect to /login)
    WS  /      the page's websocket: signed in, same origin (the middleware checked),
               then a one-time ticket (`Admission`) and a connection to viser's loopback
               port; messages are passed both ways unchanged

A browser without a session never reaches viser: its upgrade is refused (403) before any
scene message. The UI is not up until the kernels are compiled: meanwhile `/` says so.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from pathlib import Path
from typing import Any

import viser
import websockets
import websockets.asyncio.client
from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.access.web import identity_of
from app.ui._admission import TICKET_HEADER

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
    try:
        upstream = await websockets.asyncio.client.connect(
            f"ws://127.0.0.1:{ui.port}",
            subprotocols=[protocol] if protocol else None,
            additional_headers={TICKET_HEADER: ui.admission.issue(identity)},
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


async def _pump(browser: WebSocket, upstream: Any) -> None:
    """Pass messages both ways until either side closes, then close the other."""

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

    tasks = [asyncio.create_task(up()), asyncio.create_task(down())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        await upstream.close()
        with contextlib.suppress(Exception):
            await browser.close()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task


_PAGE: str | None = None

SIGNED_OUT_WATCH = """<script>
// EMMA station: a page whose sign-in has gone (signed out, expired, user removed) goes to
// the login page as soon as its connection closes, instead of reconnecting for ever.
(() => {
  const Native = window.WebSocket;
  const check = async () => {
    try {
      const me = await (await fetch("/api/v1/me", {credentials: "same-origin"})).json();
      if (me.user === null) window.location.href = "/login?next=/";
    } catch (error) {}
  };
  class Watched extends Native {
    constructor(...args) {
      super(...args);
      this.addEventListener("close", check);
    }
  }
  window.WebSocket = Watched;
})();
</script>"""
"""Runs before viser's own script (the page's first)."""


def _page() -> str:
    global _PAGE
    if _PAGE is None:
        page = VISER_PAGE.read_text(encoding="utf-8")
        at = page.find("<script")
        _PAGE = page[:at] + SIGNED_OUT_WATCH + page[at:] if at >= 0 else page
    return _PAGE
