"""Named dependencies of the routes: the station, the API key, REST control, path objects."""

from __future__ import annotations

import secrets
from typing import Annotated, Any, TypeVar

from fastapi import Depends, Header, Path, Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ValidationError

from app.errors import ApiKeyInvalidError, ApiKeyMissingError
from app.jobs import JobRecord
from app.station import Station
from app.tables import check_table_name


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


def require_api_key(
    station: StationDep,
    x_api_key: Annotated[str | None, Header(description="The station's API key.")] = None,
) -> None:
    """Refuse a write when the station has an API key and the request lacks it."""
    expected = station.settings.api_key
    if expected is None:
        return
    if not x_api_key:
        raise ApiKeyMissingError(
            "this station requires an API key for write routes: send it in the X-API-Key header"
        )
    if not secrets.compare_digest(x_api_key.encode(), expected.get_secret_value().encode()):
        raise ApiKeyInvalidError("the X-API-Key header does not match the station's API key")


def require_rest_control(station: StationDep) -> None:
    """Refuse a REST motion command while a browser operator holds control (409)."""
    station.require_rest_control()


WriteAccess = Depends(require_api_key)
RestControl = Depends(require_rest_control)


def table_name(
    name: Annotated[str, Path(description="A table name: letters, digits, '_' or '-'.")],
) -> str:
    """The `{name}` path parameter, refused (422) when it is path-like."""
    return check_table_name(name)


TableNameDep = Annotated[str, Depends(table_name)]


def get_job(
    station: StationDep, job_id: Annotated[str, Path(description="The job's id.")]
) -> JobRecord:
    """The job of the `{job_id}` path parameter (404 when unknown)."""
    return station.jobs.get(job_id)


JobDep = Annotated[JobRecord, Depends(get_job)]
