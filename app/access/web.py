"""The station's door: who a request is from, and whether it may come in at all.

`Gate` turns a request's credentials into an `Identity` (a bearer token in
`Authorization`, or the signed session cookie a sign-in set), issues the one-time login
tickets that `emma serve` prints (like Jupyter's), and signs and reads session cookies
(itsdangerous, with a key kept in `<data>/session.key`). `GateMiddleware`, in front of
everything on the one port (REST, the page, the UI's websocket), refuses before any
route runs:

- a `Host` header that is not a loopback name, the bound address, this machine's name or
  one of `allowed_hosts` (DNS rebinding);
- a state-changing request, or any websocket upgrade, whose `Origin` is another site
  (cross-site request forgery; the e-stop is the exception: a stop is never refused).

It leaves the identity in the request's state (`identity_of(request)`): routes and the UI
gateway apply the role policy (`app.access.roles`) to it.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import socket
import threading
import time
from collections.abc import Mapping
from dataclasses import replace
from http.cookies import SimpleCookie
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from itsdangerous import BadSignature, URLSafeTimedSerializer
from starlette.types import ASGIApp, Receive, Scope, Send

from app.access.roles import ANONYMOUS, Identity
from app.access.store import AccessStore, User
from app.settings import Settings, is_loopback

SESSION_COOKIE = "emma_session"
_HOST = re.compile(r"(\[[0-9a-f:.]+\]|[a-z0-9][a-z0-9.-]*)(?::[0-9]{1,5})?")
"""A Host header: a name, an IPv4 address or a bracketed IPv6 one, then maybe a port."""
LOCAL_USER = "local"
"""The user that `emma serve`'s printed login URL signs in (an admin, no password)."""
TICKET_TTL_S = 24 * 3600.0
"""How long a printed login URL stays good (it works once)."""
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
ESTOP_PATH = "/api/v1/estop"


class Gate:
    """Credentials to identities, login tickets and session cookies for one station."""

    def __init__(self, settings: Settings, store: AccessStore) -> None:
        self.settings = settings
        self.store = store
        self._signer = URLSafeTimedSerializer(_session_key(settings.data), salt="emma-session")
        self._tickets: dict[str, float] = {}
        self._lock = threading.Lock()
        names = {"localhost", "127.0.0.1", "::1", socket.gethostname().lower()}
        if settings.host not in ("0.0.0.0", "::", ""):
            names.add(settings.host.lower().strip("[]"))
        self.allowed_hosts = frozenset(names | set(settings.allowed_hosts))

    # ------------------------------------------------------------------ who

    def identify(self, headers: Mapping[str, str]) -> Identity:
        """The identity of a request's headers (lower-case names): token, else cookie."""
        authorization = headers.get("authorization", "")
        if authorization:
            scheme, _, token = authorization.partition(" ")
            match = self.store.identify_token(token.strip()) if scheme.lower() == "bearer" else None
            if match is None:
                return ANONYMOUS
            user, token_id = match
            return Identity(user.name, user.role, "token", f"token-{token_id}", token_id)
        session = self.session_of(headers.get("cookie", ""))
        found = None if session is None else self.store.identify_session(session)
        if found is None:
            return ANONYMOUS
        return Identity(found.name, found.role, "session", credential=session)

    def recheck(self, identity: Identity) -> tuple[Identity, str | None]:
        """`identity` as it stands now in the store (a right revoked since it signed in is
        gone at once), and what changed, in words (None: nothing). A session signed out,
        expired or of a removed user, or a revoked token: not signed in any more."""
        if identity.via not in ("session", "token") or identity.credential is None:
            return identity, None
        if identity.via == "session":
            found = self.store.identify_session(identity.credential)
            gone = "the session was signed out, has expired or its user was removed"
        else:
            found = self.store.user_of_token_id(identity.credential)
            gone = "the token was revoked or its user removed"
        if found is None:
            return replace(ANONYMOUS, client=identity.client), gone
        now = replace(identity, user=found.name, role=found.role)
        if found.role != identity.role:
            return now, f"{found.name}'s role changed from {identity.role} to {found.role}"
        return now, None

    def session_of(self, cookie_header: str) -> str | None:
        """The session id in a Cookie header, if its signature and age are good."""
        cookies: SimpleCookie = SimpleCookie()
        try:
            cookies.load(cookie_header)
        except Exception:
            return None
        morsel = cookies.get(SESSION_COOKIE)
        if morsel is None:
            return None
        try:
            value = self._signer.loads(morsel.value, max_age=int(self.settings.session_ttl_s))
        except BadSignature:
            return None
        return value if isinstance(value, str) else None

    # ------------------------------------------------------------------ sessions

    def sign_in(self, user: User) -> str:
        """A new session for `user`; returns the Set-Cookie value."""
        session = self.store.create_session(user.name, ttl_s=self.settings.session_ttl_s)
        return self.cookie(self._signer.dumps(session), max_age=self.settings.session_ttl_s)

    def sign_out(self, cookie_header: str) -> str:
        """End the cookie's session; returns the Set-Cookie value that clears it."""
        session = self.session_of(cookie_header)
        if session is not None:
            self.store.end_session(session)
        return self.cookie("", max_age=0)

    def cookie(self, value: str, *, max_age: float) -> str:
        secure = "; Secure" if self.settings.tls else ""
        return (
            f"{SESSION_COOKIE}={value}; Path=/; Max-Age={int(max_age)}; HttpOnly; "
            f"SameSite=Strict{secure}"
        )

    # ------------------------------------------------------------------ the printed URL

    def login_ticket(self) -> str:
        """A one-time ticket that signs in the local admin (the user who started the
        station owns it): `emma serve` prints it as a URL."""
        if self.store.user(LOCAL_USER) is None:
            self.store.add_user(LOCAL_USER, "admin", None)
        ticket = secrets.token_urlsafe(24)
        with self._lock:
            self._tickets[ticket] = time.monotonic() + TICKET_TTL_S
        return ticket

    def redeem(self, ticket: str) -> User | None:
        """The local user for a live ticket (which is spent), else None."""
        with self._lock:
            expires = self._tickets.pop(ticket, None)
        if expires is None or time.monotonic() > expires:
            return None
        return self.store.user(LOCAL_USER)

    # ------------------------------------------------------------------ the door

    def host_allowed(self, host_header: str) -> bool:
        """A `Host` header that names this station: a name or address, and at most a port
        of digits (nothing else: `localhost:8080@evil.example` names evil.example)."""
        match = _HOST.fullmatch(host_header.strip().lower())
        if match is None:
            return False
        host = match.group(1).strip("[]")
        return host in self.allowed_hosts or is_loopback(host)

    def same_origin(self, origin: str, host_header: str) -> bool:
        parts = urlsplit(origin)
        scheme = "https" if self.settings.tls else "http"
        return parts.scheme == scheme and parts.netloc.lower() == host_header.strip().lower()


def identity_of(request: Any) -> Identity:
    """The identity the middleware found for a request (anonymous if none)."""
    identity = getattr(request, "state", None) and getattr(request.state, "identity", None)
    return identity if isinstance(identity, Identity) else ANONYMOUS


class GateMiddleware:
    """ASGI middleware: Host and Origin checks, then the identity into the scope's state."""

    def __init__(self, app: ASGIApp, gate: Gate) -> None:
        self.app = app
        self.gate = gate

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        raw = scope["headers"]
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in raw}
        host = headers.get("host", "")
        estop = scope.get("path") == ESTOP_PATH
        changes = scope["type"] == "websocket" or scope.get("method") not in SAFE_METHODS
        origin = headers.get("origin")
        why = None
        identity = ANONYMOUS
        if sum(1 for k, _ in raw if k.lower() == b"host") > 1:
            why = "a request may carry one Host header, not several"
        elif not self.gate.host_allowed(host):
            why = (
                f"Host {host!r} is not one this station answers to (allowed: "
                f"{', '.join(sorted(self.gate.allowed_hosts))}; add it with --allowed-hosts)"
            )
        elif (
            changes and not estop and origin is not None and not self.gate.same_origin(origin, host)
        ):
            why = f"a request from another site ({origin}) may not change anything here"
        else:
            identity = self.gate.identify(headers)
            fetched_here = headers.get("sec-fetch-site") in ("same-origin", "none")
            # A browser always names its page's origin on a change; a request that carries
            # the session cookie without it did not come from this station's pages (a
            # bearer token needs no Origin: that is a script).
            if (
                changes
                and not estop
                and identity.via == "session"
                and origin is None
                and (not fetched_here)
            ):
                why = (
                    "a change signed in by the session cookie must come from this "
                    "station's own pages (it carries no Origin header)"
                )
        if why is not None:
            await _refuse(scope, receive, send, why)
            return
        scope.setdefault("state", {})["identity"] = identity
        await self.app(scope, receive, send)


async def _refuse(scope: Scope, receive: Receive, send: Send, why: str) -> None:
    """403, before any route: a problem document, or a refused websocket upgrade."""
    if scope["type"] == "websocket":
        await receive()  # websocket.connect
        await send({"type": "websocket.close", "code": 1008, "reason": why[:120]})
        return
    body = json.dumps(
        {
            "type": "urn:emma:problem:request-refused",
            "title": "Request refused",
            "status": 403,
            "detail": why,
            "instance": scope.get("path", ""),
        }
    ).encode()
    await send(
        {
            "type": "http.response.start",
            "status": 403,
            "headers": [
                (b"content-type", b"application/problem+json"),
                (b"content-length", str(len(body)).encode()),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


def _session_key(data: Path) -> bytes:
    """The key that signs session cookies: made once per data folder, readable by the
    station's user only."""
    path = Path(data) / "session.key"
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        pass
    key = secrets.token_bytes(32)
    try:
        descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:  # made by another process meanwhile
        return path.read_bytes()
    with os.fdopen(descriptor, "wb") as file:
        file.write(key)
    return key
