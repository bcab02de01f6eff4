"""RFC 9457 problem details for every error the API answers, validation errors included.

Every error body is `application/problem+json` with `type`, `title`, `status`, `detail`
and `instance` (the request path); validation problems add `errors`, one entry per bad
field (`loc`, `message`). Named errors map by class: `app.errors.StationError` carries its
status; `emma` errors that describe bad input are 422, unusable tables 422.
"""

from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.errors import StationError
from emma.control.controller import (
    CancelledCommandError,
    ControlHeldError,
    ModeError,
    OutOfWorkspaceError,
)
from emma.errors import (
    CancelledError,
    DriveLinkError,
    EmmaError,
    ModelMismatchError,
    TableError,
)

PROBLEM_MEDIA_TYPE = "application/problem+json"
TYPE_PREFIX = "urn:emma:problem:"

log = logging.getLogger(__name__)


class FieldProblem(BaseModel):
    """One invalid field of a request."""

    loc: list[str | int] = Field(description="Where: body, query, path or header, then keys.")
    message: str
    type: str


class Problem(BaseModel):
    """An RFC 9457 problem details object (some kinds add members: `nearest_ft`, `reason`)."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(description="A URI naming the kind of problem (urn:emma:problem:...).")
    title: str
    status: int
    detail: str
    instance: str | None = None
    errors: list[FieldProblem] | None = None


class ProblemResponse(JSONResponse):
    media_type = PROBLEM_MEDIA_TYPE


def problem_response(
    request: Request,
    *,
    status: int,
    slug: str,
    title: str,
    detail: str,
    errors: list[dict[str, Any]] | None = None,
    headers: dict[str, str] | None = None,
    **extensions: Any,
) -> ProblemResponse:
    """A problem details response; `extensions` become extra members (RFC 9457 3.2)."""
    body: dict[str, Any] = {
        "type": TYPE_PREFIX + slug,
        "title": title,
        "status": status,
        "detail": detail,
        "instance": request.url.path,
        **extensions,
    }
    if errors is not None:
        body["errors"] = errors
    return ProblemResponse(body, status_code=status, headers=headers)


def _station_error(request: Request, error: Exception) -> ProblemResponse:
    assert isinstance(error, StationError)
    headers = dict(getattr(error, "headers", None) or {})
    retry_after_s = getattr(error, "retry_after_s", None)
    if retry_after_s is not None:
        headers["Retry-After"] = str(max(1, math.ceil(retry_after_s)))
    return problem_response(
        request,
        status=error.status,
        slug=error.slug,
        title=error.title,
        detail=str(error),
        headers=headers or None,
    )


# Most specific first: (class, status, slug, title).
_EMMA_PROBLEMS: tuple[tuple[type[EmmaError], int, str, str], ...] = (
    (ControlHeldError, 409, "operator-holds-control", "A browser operator holds control"),
    (CancelledCommandError, 503, "command-cancelled", "Command cancelled: nothing moved"),
    (DriveLinkError, 503, "drive-link-lost", "The link to the drives is lost"),
    (ModeError, 409, "mode-conflict", "Not allowed in the present mode or stop"),
    (OutOfWorkspaceError, 422, "out-of-workspace", "Target out of the workspace"),
    (ModelMismatchError, 422, "table-model-mismatch", "Table trained for another model"),
    (TableError, 422, "table-unusable", "Table cannot be used"),
    (CancelledError, 409, "cancelled", "Cancelled"),
)


def problem_of(error: Exception) -> tuple[int, str, str]:
    """(status, slug, title) of a station's or the robot's error, as the API answers it
    (a websocket sends the same in a message)."""
    if isinstance(error, StationError):
        return error.status, error.slug, error.title
    known = [entry for entry in _EMMA_PROBLEMS if isinstance(error, entry[0])]
    if known:
        return known[0][1:]
    slug = _kebab(type(error).__name__.removesuffix("Error")) or "robot-error"
    title = "Invalid robot input" if isinstance(error, ValueError) else "Refused by the robot"
    return 422, slug, title


def _emma_error(request: Request, error: Exception) -> ProblemResponse:
    assert isinstance(error, EmmaError)
    status, slug, title = problem_of(error)
    extensions: dict[str, Any] = {}
    if isinstance(error, OutOfWorkspaceError):
        # The nearest reachable point, so that a client can offer it.
        x, y, z = (float(v) for v in error.nearest_ft)
        extensions = {"nearest_ft": {"x_ft": x, "y_ft": y, "z_ft": z}, "reason": error.reason}
    return problem_response(
        request, status=status, slug=slug, title=title, detail=str(error), **extensions
    )


def _validation_error(request: Request, error: Exception) -> ProblemResponse:
    assert isinstance(error, RequestValidationError)
    fields = []
    for item in error.errors():
        loc = [part if isinstance(part, int) else str(part) for part in item.get("loc", ())]
        message = str(item.get("msg", "invalid"))
        if item.get("type") == "finite_number" or _has_non_finite(item.get("input")):
            message = "must be a finite number (NaN and infinity are not allowed)"
        fields.append({"loc": loc, "message": message, "type": str(item.get("type", ""))})
    summary = "; ".join(f"{'.'.join(str(p) for p in f['loc'])}: {f['message']}" for f in fields[:5])
    return problem_response(
        request,
        status=422,
        slug="validation-error",
        title="Invalid request",
        detail=summary or "the request does not match its schema",
        errors=fields,
    )


def _allowed_methods(request: Request) -> str:
    """Every method the description gives this path (a 405's `Allow`), not only the
    first route's."""
    import re

    methods: set[str] = set()
    for template, item in request.app.openapi().get("paths", {}).items():
        pattern = re.sub(r"\{[^}:]+:path\}", ".+", template)
        pattern = re.sub(r"\{[^}]+\}", "[^/]+", pattern)
        if re.fullmatch(pattern, request.url.path):
            methods |= {m.upper() for m in item if m in ("get", "put", "post", "delete", "patch")}
    return ", ".join(sorted(methods))


def _http_error(request: Request, error: Exception) -> ProblemResponse:
    assert isinstance(error, StarletteHTTPException)
    if error.status_code == 405:
        error.headers = {**(error.headers or {}), "Allow": _allowed_methods(request)}
    titles = {404: "Not found", 405: "Method not allowed", 401: "Unauthorized"}
    detail = error.detail if isinstance(error.detail, str) else str(error.detail)
    if error.status_code == 404 and detail == "Not Found":
        detail = f"no resource at {request.url.path}; the API is under /api/v1 (see /docs)"
    return problem_response(
        request,
        status=error.status_code,
        slug=_kebab(titles.get(error.status_code, f"http-{error.status_code}")),
        title=titles.get(error.status_code, "HTTP error"),
        detail=detail,
        headers=dict(error.headers) if error.headers else None,
    )


def _disk_full(error: BaseException) -> bool:
    import errno
    import sqlite3

    if isinstance(error, OSError) and error.errno == errno.ENOSPC:
        return True
    return isinstance(error, sqlite3.OperationalError) and "full" in str(error).lower()


def _unexpected_error(request: Request, error: Exception) -> ProblemResponse:
    if _disk_full(error):
        log.error("disk full on %s %s: %s", request.method, request.url.path, error)
        return problem_response(
            request,
            status=503,
            slug="disk-full",
            title="Disk full",
            detail=f"the station's disk is full ({error}); nothing was changed",
            headers={"Retry-After": "10"},
        )
    log.error("unexpected error on %s %s", request.method, request.url.path, exc_info=error)
    return problem_response(
        request,
        status=500,
        slug="internal-error",
        title="Internal error",
        detail=f"the station failed on this request ({type(error).__name__}); see its log",
    )


def install_problem_handlers(app: FastAPI) -> None:
    """Answer every error of `app` as a problem details object."""
    app.add_exception_handler(StationError, _station_error)
    app.add_exception_handler(EmmaError, _emma_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _unexpected_error)


def _kebab(name: str) -> str:
    out = []
    for i, ch in enumerate(name):
        if ch.isupper() and i:
            out.append("-")
        out.append(ch.lower() if ch.isalnum() else "-")
    return "".join(out).strip("-")


def _has_non_finite(value: Any) -> bool:
    return isinstance(value, float) and not math.isfinite(value)


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI `responses=` entries: these statuses answer a `Problem`."""
    return {status: {"model": Problem, "content": {PROBLEM_MEDIA_TYPE: {}}} for status in statuses}
