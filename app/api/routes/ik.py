"""IK queries from the active table, without motion (batch).

A batch of 10 000 points is a 260 kB body and a 4 MB answer. Both are parsed and written
off the event loop, in a worker thread, and the answer is written in slices, so that no
single call holds the interpreter for long: the e-stop and every other request go on
being served while big batches are solved.
"""

from __future__ import annotations

import anyio
import anyio.to_thread
import numpy as np
from fastapi import APIRouter, Request, Response

from app.api.convert import ik_json, plan_out
from app.api.deps import StationDep, Watch, parse_body, request_body_schema
from app.api.problems import problem_responses
from app.api.schemas.requests import IKIn, TargetIn
from app.api.schemas.responses import IKOut, PlanOut
from app.station import Station

router = APIRouter(tags=["ik"], dependencies=[Watch])


@router.post(
    "/ik",
    summary="Joint angles for a batch of TCP targets from the active table (no motion)",
    response_model=IKOut,
    responses=problem_responses(401, 403, 409, 422),
    openapi_extra=request_body_schema(IKIn),
)
async def solve_ik(station: StationDep, request: Request) -> Response:
    raw = await request.body()
    # Bulk queries take turns (`ik_concurrency` at once): more would only share the same
    # cores and the interpreter more finely, and slow every other request down with them.
    limiter: anyio.CapacityLimiter = request.app.state.ik_limiter
    return await anyio.to_thread.run_sync(_solve, station, raw, limiter=limiter)


def _solve(station: Station, raw: bytes) -> Response:
    body = parse_body(IKIn, raw)
    ik = station.require_table("IK").ik
    result = ik.solve(np.asarray(body.points_ft), refine=body.refine)
    return Response(ik_json(result, include_raw=body.include_raw), media_type="application/json")


@router.post(
    "/plan",
    summary="What a robotic target would do: path, length, duration, joint motion (no motion)",
    responses=problem_responses(401, 403, 409, 422),
)
def plan(station: StationDep, body: TargetIn) -> PlanOut:
    return plan_out(station.preview_target((body.x_ft, body.y_ft, body.z_ft)))
