"""The OpenAPI description, completed with what the routes really send.

FastAPI describes each route's success and its declared errors. `complete_openapi` adds,
for every operation: every error answered as `application/problem+json` (the `Problem`
schema); 401 and 403 where a role is needed, 413 where a body is taken, 422 where input
is validated, 503 where the controller's state is needed; the two credentials as security
schemes (a bearer token, the session cookie), open routes marked so; and links from the
answers that name a job or a table to the operations on it.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from app.api.problems import PROBLEM_MEDIA_TYPE, Problem

OPEN = {("get", "/api/v1/health"), ("post", "/api/v1/estop"), ("get", "/api/v1/me")}
"""Operations that need no credential."""
WITHOUT_CONTROLLER = {
    ("get", "/api/v1/health"),
    ("get", "/api/v1/me"),
    ("get", "/api/v1/audit"),
    ("get", "/api/v1/recordings"),
    ("get", "/api/v1/recordings/{name}"),
}
LINKS: dict[tuple[str, str, str], dict[str, tuple[str, str, str]]] = {
    ("post", "/api/v1/training-jobs", "202"): {
        "job": ("get", "/api/v1/training-jobs/{job_id}", "$response.body#/id"),
        "cancel": ("post", "/api/v1/training-jobs/{job_id}/cancel", "$response.body#/id"),
    },
    ("get", "/api/v1/training-jobs/{job_id}", "200"): {
        "cancel": ("post", "/api/v1/training-jobs/{job_id}/cancel", "$response.body#/id"),
    },
    ("get", "/api/v1/tables", "200"): {
        "table": ("get", "/api/v1/tables/{name}", "$response.body#/0/name"),
        "plot": ("get", "/api/v1/tables/{name}/plot.png", "$response.body#/0/name"),
    },
    ("get", "/api/v1/controller/table", "200"): {
        "table": ("get", "/api/v1/tables/{name}", "$response.body#/name"),
    },
    ("get", "/api/v1/recordings", "200"): {
        "recording": ("get", "/api/v1/recordings/{name}", "$response.body#/files/0/name"),
    },
}
"""OpenAPI links: (method, path, status) -> name -> (the operation it leads to, the value of
its one path parameter). None to a job's event stream: it lasts as long as the job."""
STREAM_DATA = {
    "/api/v1/state/stream": "StateOut",
    "/api/v1/training-jobs/{job_id}/events": "TrainingJobOut",
}
"""The model of each event stream's data."""
REASONS = {
    401: "Not signed in (a bearer token or the session cookie is needed).",
    403: "The role does not allow it, or the request comes from another site.",
    404: "No such resource.",
    409: "The station's state does not allow it now (the reason says why).",
    413: "The body is over this route's limit.",
    422: "The input is not valid (the reason says what is allowed).",
    503: "The controller is starting, lost or restarting; retry shortly.",
}


def complete_openapi(app: FastAPI) -> dict[str, Any]:
    """The app's OpenAPI description (built once, then cached on the app)."""
    if app.openapi_schema is not None:
        return app.openapi_schema
    schema = get_openapi(
        title=app.title,
        version=app.version,
        summary=app.summary,
        description=app.description,
        routes=app.routes,
    )
    components = schema.setdefault("components", {})
    schemas = components.setdefault("schemas", {})
    if "Problem" not in schemas:  # FastAPI has it (with FieldProblem) once a route names it
        schemas["Problem"] = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    components["securitySchemes"] = {
        "bearer": {
            "type": "http",
            "scheme": "bearer",
            "description": "A token from `emma users token NAME`.",
        },
        "session": {
            "type": "apiKey",
            "in": "cookie",
            "name": "emma_session",
            "description": "The cookie a sign-in at /login sets.",
        },
    }
    schema["security"] = [{"bearer": []}, {"session": []}]
    problem = {PROBLEM_MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}}
    for path, item in schema.get("paths", {}).items():
        for method, operation in item.items():
            if not isinstance(operation, dict) or "responses" not in operation:
                continue
            key = (method, path)
            responses = operation["responses"]
            statuses = {422}
            if key in OPEN:
                operation["security"] = [{}, {"bearer": []}, {"session": []}]
            else:
                statuses |= {401, 403}
            if "requestBody" in operation:
                statuses |= {413}
            if path.startswith("/api/v1/") and key not in WITHOUT_CONTROLLER:
                statuses |= {503}
            for status in statuses:
                responses.setdefault(str(status), {"description": REASONS[status]})
            for status, response in responses.items():
                _event_stream_as_text(response, STREAM_DATA.get(path))
                if status.isdigit() and int(status) >= 400:
                    response["content"] = problem
                    response.setdefault("description", REASONS.get(int(status), "An error."))
    _add_links(schema)
    components["schemas"].pop("HTTPValidationError", None)
    components["schemas"].pop("ValidationError", None)
    app.openapi_schema = schema
    return schema


def _add_links(schema: dict[str, Any]) -> None:
    """The `LINKS` on their responses, naming operations by their operationId."""
    paths = schema.get("paths", {})
    for (method, path, status), links in LINKS.items():
        response = paths[path][method]["responses"][status]
        for name, (to_method, to_path, value) in links.items():
            parameter = to_path.rsplit("{", 1)[1].split("}", 1)[0]
            response.setdefault("links", {})[name] = {
                "operationId": paths[to_path][to_method]["operationId"],
                "parameters": {parameter: value},
            }


def _event_stream_as_text(response: dict[str, Any], data_model: str | None) -> None:
    """An event stream's `itemSchema` (OpenAPI 3.2, which FastAPI writes) as a `schema` of
    the 3.1 this description declares (one event, as schemathesis reads it), its data the
    JSON of `data_model`."""
    stream = response.get("content", {}).get("text/event-stream")
    if stream is None or "itemSchema" not in stream:
        return
    event = stream.pop("itemSchema")
    if data_model is not None:
        event["properties"]["data"] = {
            "type": "string",
            "contentMediaType": "application/json",
            "contentSchema": {"$ref": f"#/components/schemas/{data_model}"},
        }
    stream["schema"] = {**event, "description": "One server-sent event."}
