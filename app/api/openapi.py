"""The OpenAPI description, completed with what the routes really send.

FastAPI describes each route's success and its declared errors. `complete_openapi` adds,
for every operation: every error answered as `application/problem+json` (the `Problem`
schema); 401 and 403 where a role is needed, 413 where a body is taken, 422 where input
is validated, 503 where the controller's state is needed; and the two credentials as
security schemes (a bearer token, the session cookie), open routes marked so.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from app.api.problems import PROBLEM_MEDIA_TYPE, Problem

OPEN = {("get", "/api/v1/health"), ("post", "/api/v1/estop"), ("get", "/api/v1/me")}
"""Operations that need no credential."""
WITHOUT_CONTROLLER = {("get", "/api/v1/health"), ("get", "/api/v1/me"), ("get", "/api/v1/audit")}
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
                if status.isdigit() and int(status) >= 400:
                    response["content"] = problem
                    response.setdefault("description", REASONS.get(int(status), "An error."))
    components["schemas"].pop("HTTPValidationError", None)
    components["schemas"].pop("ValidationError", None)
    app.openapi_schema = schema
    return schema
