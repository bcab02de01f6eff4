"""Only browsers that came through the station's door get into the viser server.

viser listens on a loopback port and checks nobody. The station's gateway (the websocket
route `/` of the one public port, `app.ui._gateway`) signs the browser in first, then
asks `Admission.issue` for a one-time ticket bound to the browser's identity and opens
the upstream connection to viser with it in the `X-Emma-Ticket` header. Before viser
sends a connection anything, `Admission` (installed as viser's first connection callback)
reads that header: a known ticket admits the client with its identity; none, a spent or a
stale one closes the connection there, before any scene message. So a process on this
machine that finds viser's port directly still gets nothing (`app.ui._connections`).
"""

from __future__ import annotations

import re
import secrets
import threading
import time
from collections.abc import Callable
from typing import Any

from app.access.roles import Identity
from app.ui._connections import guard

TICKET_HEADER = "X-Emma-Ticket"
PAGE_PARAMETER = "emma_page"
"""The query parameter of the page's websocket that carries the page's own token."""
PAGE_TOKEN = re.compile(r"[A-Za-z0-9_-]{16,64}")
"""What a page's token looks like (the page makes 32 hex digits)."""
TICKET_TTL_S = 10.0
"""A ticket is used within this long of being issued, or never."""


class Admission:
    """One-time tickets from the gateway, checked as viser accepts each connection."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._tickets: dict[str, tuple[Identity, float, str | None]] = {}
        self._admitted: dict[int, Identity] = {}
        self._pages: dict[str, int] = {}  # a page's token -> its viser client
        self._page_of: dict[int, str] = {}

    def issue(self, identity: Identity, page: str | None = None) -> str:
        """A ticket for one connection of `identity` (the gateway sends it upstream);
        `page`: the token the page made up for itself (`PAGE_TOKEN`), so that its other
        channels (the jog pad's websocket) can say which viser client they belong to."""
        ticket = secrets.token_urlsafe(24)
        now = time.monotonic()
        with self._lock:
            for old in [t for t, (_, at, _) in self._tickets.items() if now - at > TICKET_TTL_S]:
                del self._tickets[old]
            self._tickets[ticket] = (identity, now, page)
        return ticket

    def identity(self, client_id: int) -> Identity | None:
        """The identity viser client `client_id` was admitted with, or None."""
        with self._lock:
            return self._admitted.get(client_id)

    def page_client(self, page: str, identity: Identity) -> int | None:
        """The viser client of the page whose token is `page`, when `identity` is the one
        it was admitted with (the same sign-in: a session's or a token's credential)."""
        with self._lock:
            client_id = self._pages.get(page)
            admitted = None if client_id is None else self._admitted.get(client_id)
        if admitted is None or client_id is None:
            return None
        same = admitted.via == identity.via and admitted.credential == identity.credential
        return client_id if same and identity.signed_in else None

    def forget(self, client_id: int) -> None:
        with self._lock:
            self._admitted.pop(client_id, None)
            page = self._page_of.pop(client_id, None)
            if page is not None and self._pages.get(page) == client_id:
                del self._pages[page]

    def _take(self, ticket: str | None) -> tuple[Identity, str | None] | None:
        if not ticket:
            return None
        with self._lock:
            found = self._tickets.pop(ticket, None)
        if found is None or time.monotonic() - found[1] > TICKET_TTL_S:
            return None
        return found[0], found[2]

    def install(self, server: Any, on_refused: Callable[[int], None] | None = None) -> None:
        """Check every connection of viser `server` before it is sent anything."""

        def admit(ticket: str | None, client_id: int) -> bool:
            taken = self._take(ticket)
            if taken is None:
                return False
            identity, page = taken
            with self._lock:
                self._admitted[client_id] = identity
                if page is not None and page not in self._pages:
                    self._pages[page] = client_id
                    self._page_of[client_id] = page
            return True

        guard(
            server,
            admit,
            header=TICKET_HEADER,
            refusal="not signed in: open the station's own address",
            on_refused=on_refused,
        )


RIGHTS_CLOSE_CODE = 4001
"""The websocket close code of a browser whose rights changed (the page then reloads: to
the login page, or the UI for its new role)."""


def close_client(server: Any, client_id: int, code: int, reason: str) -> bool:
    """Close viser client `client_id`'s connection from any thread (the page is told
    `code` and `reason`); False when it is not connected."""
    import asyncio

    websock = server._websock_server
    live = websock._live_connections.get(client_id)
    loop = websock._background_event_loop
    if live is None or loop is None:
        return False
    asyncio.run_coroutine_threadsafe(live.close(code, reason[:120]), loop)
    return True
