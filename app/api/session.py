"""Signing in and out: `/login` (the form, the printed one-time URL, JSON for scripts) and
`/logout`. Outside `/api/v1`: these are pages a person opens.

A sign-in sets the session cookie (HttpOnly, SameSite=Strict, Secure under TLS) and is
recorded in the audit trail; so is every failed attempt and every sign-out.
"""

from __future__ import annotations

import html
import math
from typing import Annotated

from fastapi import APIRouter, Form, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response

from app.access.roles import Identity
from app.access.store import User
from app.access.web import identity_of
from app.api.deps import StationDep
from app.errors import SignInThrottledError, WorkBusyError

router = APIRouter(include_in_schema=False)


def safe_next(target: str | None) -> str:
    """Only a path of this station (no scheme, no host: no open redirect)."""
    if not target or not target.startswith("/") or target.startswith("//") or "\\" in target:
        return "/"
    return target


def _signed_in(station: StationDep, user: User, how: str, target: str, json: bool) -> Response:
    actor = Identity(user.name, user.role, "session")
    station.audit.record("sign-in", actor, "ui", {"with": how})
    response: Response
    if json:
        response = JSONResponse({"user": user.name, "role": user.role})
    else:
        response = RedirectResponse(safe_next(target), status_code=303)
    response.headers["set-cookie"] = station.gate.sign_in(user)
    return response


@router.get("/login")
def login_page(
    station: StationDep,
    request: Request,
    ticket: Annotated[str | None, Query(max_length=200)] = None,
    next: Annotated[str | None, Query(max_length=500)] = None,
) -> Response:
    if ticket is not None:
        user = station.gate.redeem(ticket)
        if user is not None:
            return _signed_in(station, user, "one-time login URL", next or "/", json=False)
        station.audit.record(
            "sign-in",
            identity_of(request),
            "ui",
            {"with": "one-time login URL"},
            outcome="refused",
            reason="the login URL was used already or has expired",
        )
        return _form(next, "This login URL was used already or has expired: sign in below, or "
                     "restart `emma serve` for a new one.", status=401)  # fmt: skip
    return _form(next, None)


@router.post("/login")
def login(
    station: StationDep,
    request: Request,
    user: Annotated[str, Form(max_length=64)],
    password: Annotated[str, Form(max_length=1024)],
    next: Annotated[str | None, Form(max_length=500)] = None,
) -> Response:
    wants_json = "application/json" in request.headers.get("accept", "")
    client = request.client.host if request.client is not None else "unknown"
    try:
        # Before any hashing: a guesser gets its answer at once and costs nothing.
        station.throttle.check(user, client)
        # argon2 in the sign-in worker process; this thread only waits.
        found = station.access.verify_password(user, password)
    except (SignInThrottledError, WorkBusyError) as error:
        # A throttled guesser is recorded once a minute, with how many went unrecorded.
        unreported = getattr(error, "unreported", 0)
        if unreported is not None:
            station.audit.record(
                "sign-in",
                identity_of(request),
                "ui",
                {"user": user[:64], "with": "password", "not_recorded_before": unreported},
                outcome="refused",
                reason=str(error),
            )
        wait = str(max(1, math.ceil(error.retry_after_s)))
        if wants_json:
            return JSONResponse({"detail": str(error)}, status_code=429,
                                headers={"Retry-After": wait})  # fmt: skip
        return _form(next, f"{str(error).capitalize()}.", status=429, retry_after=wait)
    if found is not None:
        station.throttle.succeeded(user, client)
        return _signed_in(station, found, "password", next or "/", json=wants_json)
    station.throttle.failed(user, client)
    station.audit.record(
        "sign-in",
        identity_of(request),
        "ui",
        {"user": user[:64], "with": "password"},
        outcome="refused",
        reason="wrong user name or password",
    )
    if wants_json:
        return JSONResponse({"detail": "wrong user name or password"}, status_code=401)
    return _form(next, "Wrong user name or password.", status=401)


@router.get("/logout")
def logout_page(request: Request) -> Response:
    """Signing out changes state, so it is a POST (a link or an image on another page
    must not sign anyone out): this page asks for it."""
    return HTMLResponse(
        """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>EMMA station: sign out</title>
<link rel="stylesheet" href="/static/style.css"></head>
<body><main class="login"><h1>EMMA station</h1>
<form method="post" action="/logout"><button type="submit">Sign out</button></form>
</main></body></html>""",
        headers={"Cache-Control": "no-store"},
    )


@router.post("/logout")
def logout(station: StationDep, request: Request) -> Response:
    actor = identity_of(request)
    if actor.signed_in:
        station.audit.record("sign-out", actor, "ui", {})
    response = RedirectResponse("/login", status_code=303)
    response.headers["set-cookie"] = station.gate.sign_out(request.headers.get("cookie", ""))
    return response


def _form(
    next_path: str | None, message: str | None, *, status: int = 200, retry_after: str | None = None
) -> HTMLResponse:
    note = f'<p class="error" role="alert">{html.escape(message)}</p>' if message else ""
    target = html.escape(safe_next(next_path), quote=True)
    return HTMLResponse(
        f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>EMMA station: sign in</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<link rel="stylesheet" href="/static/style.css"></head>
<body><main class="login"><h1>EMMA station</h1>
<p>Sign in to watch or command the arm. Whoever started the station signs in with the
login URL that <code>emma serve</code> printed.</p>{note}
<form method="post" action="/login">
<label>User <input name="user" autocomplete="username" required autofocus></label>
<label>Password <input name="password" type="password" autocomplete="current-password"
required></label>
<input type="hidden" name="next" value="{target}">
<button type="submit">Sign in</button></form>
<form method="post" action="/api/v1/estop"><button class="estop" type="submit">E-STOP
</button></form></main></body></html>""",
        status_code=status,
        headers={
            "Cache-Control": "no-store",
            **({"Retry-After": retry_after} if retry_after else {}),
        },
    )
