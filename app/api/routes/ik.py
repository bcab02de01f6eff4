"""IK queries from the active table, without motion (batch), and previews.

A batch of 10 000 points is a 260 kB body and a 4 MB answer. The body is parsed, solved and
the answer written in a worker process of the "ik" lane (`app.pool`), previews in the
"plan" lane: this process only passes bytes, so the e-stop and every other request go on
being served while big batches are solved. A full lane answers 429 with `Retry-After`.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from fastapi.exceptions import RequestValidationError

from app.api.convert import plan_out
from app.api.deps import StationDep, Watch, request_body_schema
from app.api.problems import problem_responses
from app.api.schemas.requests import IKIn, TargetIn
from app.api.schemas.responses import IKOut, PlanOut
from app.pool.tasks import ik_answer

router = APIRouter(tags=["ik"], dependencies=[Watch])


@router.post(
    "/ik",
    summary="Joint angles for a batch of TCP targets from the active table (no motion)",
    response_model=IKOut,
    responses=problem_responses(401, 403, 409, 422, 429, 503),
    openapi_extra=request_body_schema(IKIn),
)
async def solve_ik(station: StationDep, request: Request) -> Response:
    raw = await request.body()
    answer = await station.work_async("ik", ik_answer, station.ik_context("IK"), raw)
    if isinstance(answer, list):
        raise RequestValidationError([{**e, "loc": ("body", *e["loc"])} for e in answer])
    return Response(answer, media_type="application/json")


@router.post(
    "/plan",
    summary="What a robotic target would do: path, length, duration, joint motion (no motion)",
    responses=problem_responses(401, 403, 409, 422, 429, 503),
)
async def plan(station: StationDep, body: TargetIn) -> PlanOut:
    preview = await station.preview_target_async((body.x_ft, body.y_ft, body.z_ft))
    return plan_out(preview)
