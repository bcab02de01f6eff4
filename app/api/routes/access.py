"""Who am I, and the audit trail (`/api/v1/me`, `/api/v1/audit`)."""

from __future__ import annotations

from dataclasses import asdict
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response

from app.access.audit import to_csv
from app.access.roles import POLICY, allowed
from app.api.deps import Actor, StationDep, allow
from app.api.problems import problem_responses
from app.api.schemas.responses import AuditListOut, AuditRecordOut, MeOut

router = APIRouter(tags=["access"])


@router.get("/me", summary="Who this request is from, and what they may do")
async def me(actor: Actor) -> MeOut:
    return MeOut(
        user=actor.user,
        role=actor.role,
        via=actor.via,
        allowed=[action for action in POLICY if allowed(actor, action)],
    )


@router.get(
    "/audit",
    summary="The audit trail, newest first (engineer); CSV with format=csv",
    dependencies=[allow("audit")],
    response_model=AuditListOut,
    responses={
        200: {"content": {"text/csv": {}}},
        **problem_responses(401, 403, 422),
    },
)
def audit(
    station: StationDep,
    since: Annotated[str | None, Query(description="ISO 8601 UTC, inclusive.")] = None,
    until: Annotated[str | None, Query(description="ISO 8601 UTC, inclusive.")] = None,
    user: Annotated[str | None, Query(max_length=32)] = None,
    kind: Annotated[str | None, Query(max_length=32)] = None,
    limit: Annotated[int, Query(ge=1, le=10_000)] = 100,
    format: Literal["json", "csv"] = "json",
    requests: Annotated[
        bool,
        Query(description="Also each command's request, stored before it ran (written ahead)."),
    ] = False,
) -> Response:
    station.audit.flush(1.0)
    records = station.audit.query(
        since=since, until=until, user=user, kind=kind, limit=limit, requests=requests
    )
    if format == "csv":
        return Response(
            to_csv(records),
            media_type="text/csv",
            headers={"Content-Disposition": 'attachment; filename="emma-audit.csv"'},
        )
    out = AuditListOut(records=[AuditRecordOut(**asdict(r)) for r in records])
    return Response(out.model_dump_json(), media_type="application/json")
