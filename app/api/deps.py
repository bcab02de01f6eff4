"""Named dependencies of the routes: the station, who is asking and what they may do, body
parsing off the event loop, path objects."""

from __future__ import annotations

import re
from pathlib import Path as FilePath
from typing import Annotated, Any, TypeVar

from fastapi import Depends, Path, Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ValidationError

from app.access.roles import Action, Identity, require
from app.access.web import identity_of
from app.errors import InvalidObjectNameError, InvalidRecordingNameError, UnknownRecordingError
from app.jobs import JobRecord
from app.recorder.files import NAME_PATTERN as RECORDING_NAME_PATTERN
from app.station import Station
from app.tables import TABLE_NAME_PATTERN, check_table_name
from emma.world.file import NAME_PATTERN


async def get_station(request: Request) -> Station:
    """The station this app drives (set by `create_app`). Async, so that it runs on the
    event loop and never waits for a worker thread (the e-stop depends on it)."""
    station: Station = request.app.state.station
    return station


ModelT = TypeVar("ModelT", bound=BaseModel)


def parse_body(model: type[ModelT], raw: bytes) -> ModelT:
    """Validate a JSON body against `model` (in the caller's thread: routes with big bodies
    call it from a worker thread, off the event loop). Invalid: `RequestValidationError`,
    answered as a 422 problem like any other body."""
    try:
        return model.model_validate_json(raw)
    except ValidationError as error:
        errors = [
            {**item, "loc": ("body", *item["loc"])} for item in error.errors(include_url=False)
        ]
        raise RequestValidationError(errors) from None


def request_body_schema(model: type[BaseModel]) -> dict[str, Any]:
    """The OpenAPI request body of a route that parses `model` itself (`parse_body`)."""
    return {
        "requestBody": {
            "required": True,
            "content": {"application/json": {"schema": model.model_json_schema()}},
        }
    }


StationDep = Annotated[Station, Depends(get_station)]


async def get_actor(request: Request) -> Identity:
    """Who sent the request (`app.access.web.GateMiddleware` identified them)."""
    return identity_of(request)


Actor = Annotated[Identity, Depends(get_actor)]


def allow(action: Action) -> Any:
    """A dependency that refuses the request unless its sender may do `action` (401
    without a sign-in, 403 for a role too low), with the same words as the UI."""

    async def check(request: Request) -> None:
        require(identity_of(request), action)

    return Depends(check)


Watch = allow("watch")
"""Every read: a signed-in viewer or higher."""


def table_name(
    name: Annotated[
        str,
        Path(
            description="A table name: letters, digits, '_' or '-'.",
            json_schema_extra={"pattern": TABLE_NAME_PATTERN},
        ),
    ],
) -> str:
    """The `{name}` path parameter, refused (422) when it is path-like."""
    return check_table_name(name)


TableNameDep = Annotated[str, Depends(table_name)]


def object_name(
    name: Annotated[
        str,
        Path(
            description="An object's name: letters, digits, '_', '.' or '-'.",
            json_schema_extra={"pattern": NAME_PATTERN},
        ),
    ],
) -> str:
    """The `{name}` path parameter of a world object, refused (422) when not a plain name."""
    if not re.match(NAME_PATTERN, name):
        raise InvalidObjectNameError(
            f"object name {name!r} is not allowed: use 1 to 64 letters, digits, '_', '.' "
            "or '-', starting with a letter or digit"
        )
    return name


ObjectName = Annotated[str, Depends(object_name)]


def get_job(
    station: StationDep, job_id: Annotated[str, Path(description="The job's id.")]
) -> JobRecord:
    """The job of the `{job_id}` path parameter (404 when unknown)."""
    return station.jobs.get(job_id)


JobDep = Annotated[JobRecord, Depends(get_job)]


def get_recording(
    station: StationDep,
    name: Annotated[
        str,
        Path(
            description="A recording's file name: emma-YYYYMMDDTHHMMSS.mmmZ.mcap (its UTC "
            "start), as the list names it.",
            json_schema_extra={"pattern": RECORDING_NAME_PATTERN},
        ),
    ],
) -> FilePath:
    """The recording of the `{name}` path parameter: 422 unless `name` is a recording's
    file name (so never a path outside the folder), 404 when the folder has no such file."""
    if not re.fullmatch(RECORDING_NAME_PATTERN, name):
        raise InvalidRecordingNameError(
            f"{name[:80]!r} is not a recording's name: a recording is named "
            f"emma-YYYYMMDDTHHMMSS.mmmZ.mcap (its UTC start; the pattern "
            f"{RECORDING_NAME_PATTERN}), as GET /api/v1/recordings lists it"
        )
    path = station.settings.recordings_dir / name
    if not path.is_file():
        raise UnknownRecordingError(
            f"no recording {name} in the recordings folder (never made, or removed to keep "
            "the folder under its cap): GET /api/v1/recordings lists those there are"
        )
    return path


RecordingDep = Annotated[FilePath, Depends(get_recording)]
