"""Request bodies checked before any route sees them: size first, then well-formed JSON.

`BodyGuard` (ASGI middleware) on every request that carries a body:

- over its route's limit (`limit_for`: 2 MiB for `POST /api/v1/ik`, 64 KiB elsewhere,
  16 KiB for the sign-in form) it is a 413 problem, decided from `Content-Length` before a
  byte is read, or as soon as a streamed body passes the limit;
- a JSON body that is not UTF-8, not JSON, holds an integer of more digits than Python
  reads (4 300), or nests deeper than `MAX_DEPTH` levels is a 422 problem;

then the body is handed on unchanged. Bodies over 64 KiB are checked in a worker thread,
never on the event loop. NaN and infinity pass here and are refused by the schemas, with
their own words.
"""

from __future__ import annotations

import json
from typing import Any

import anyio.to_thread
from starlette.types import ASGIApp, Message, Receive, Scope, Send

MAX_DEPTH = 32
"""Deepest nesting of arrays and objects a body may have."""
DEFAULT_LIMIT = 64 * 1024
LIMITS: dict[tuple[str, str], int] = {
    ("POST", "/api/v1/ik"): 2 * 1024 * 1024,
    ("POST", "/login"): 16 * 1024,
}
THREAD_FROM = 64 * 1024
"""Bodies at least this large are parsed off the event loop."""


def limit_for(method: str, path: str) -> int:
    """The largest body (bytes) route `method path` takes."""
    return LIMITS.get((method, path.rstrip("/") or "/"), DEFAULT_LIMIT)


class BodyGuard:
    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS", "DELETE"):
            await self.app(scope, receive, send)
            return
        limit = limit_for(scope["method"], scope["path"])
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        declared = headers.get("content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            why = f"the body of {declared} bytes is over this route's limit of {limit} bytes"
            await _problem(scope, send, 413, "body-too-large", "Body too large", why)
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                why = f"the body is over this route's limit of {limit} bytes"
                await _problem(scope, send, 413, "body-too-large", "Body too large", why)
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if body and "json" in headers.get("content-type", "application/json"):
            wrong: str | None
            if size >= THREAD_FROM:
                wrong = await anyio.to_thread.run_sync(_json_problem, body)
            else:
                wrong = _json_problem(body)
            if wrong is not None:
                await _problem(scope, send, 422, "invalid-body", "Invalid body", wrong)
                return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


def _json_problem(body: bytes) -> str | None:
    """What is wrong with a JSON body, or None."""
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as error:
        return f"the body is not UTF-8 ({error.reason} at byte {error.start}); send UTF-8 JSON"
    try:
        value = json.loads(text)
    except RecursionError:
        return f"the body nests deeper than {MAX_DEPTH} levels"
    except ValueError as error:
        # Also an integer of more than 4 300 digits (Python's limit on reading one).
        return f"the body is not valid JSON: {str(error)[:200]}"
    if _depth(value) > MAX_DEPTH:
        return f"the body nests deeper than {MAX_DEPTH} levels"
    return None


def _depth(value: Any) -> int:
    """Nesting depth of arrays and objects (0 for a scalar), without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, dict):
            children = list(item.values())
        elif isinstance(item, list):
            children = item
        else:
            continue
        deepest = max(deepest, level)
        if level > MAX_DEPTH:
            return level
        stack.extend((child, level + 1) for child in children)
    return deepest


async def _problem(
    scope: Scope, send: Send, status: int, slug: str, title: str, detail: str
) -> None:
    body = json.dumps(
        {
            "type": f"urn:emma:problem:{slug}",
            "title": title,
            "status": status,
            "detail": detail,
            "instance": scope.get("path", ""),
        }
    ).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/problem+json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


DOCS_PATHS = frozenset({"/docs", "/redoc"})
DOCS_POLICY = (
    "default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data:; font-src 'self' data:; worker-src 'self' blob:; "
    "connect-src 'self'; frame-ancestors 'none'"
)
"""The docs pages load nothing from outside the station: their scripts and styles are the
station's (fastapi-offline), and the one image ReDoc's bundle names on a CDN (its logo) is
not fetched at all."""


class DocsPolicy:
    """A Content-Security-Policy on /docs and /redoc: everything from the station only."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["path"] not in DOCS_PATHS:
            await self.app(scope, receive, send)
            return

        async def with_policy(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                headers.append((b"content-security-policy", DOCS_POLICY.encode()))
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, with_policy)
