"""IK queries from the active table, without motion (batch)."""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter, Response

from app.api.deps import StationDep
from app.api.problems import problem_responses
from app.api.schemas.requests import IKIn
from app.api.schemas.responses import IKOut

router = APIRouter(tags=["ik"])


@router.post(
    "/ik",
    summary="Joint angles for a batch of TCP targets from the active table (no motion)",
    response_model=IKOut,
    responses=problem_responses(422),
)
def solve_ik(station: StationDep, body: IKIn) -> Response:
    result = station.active_table.ik.solve(np.asarray(body.points_ft), refine=body.refine)
    error_ft = np.asarray(result.error_ft, dtype=float)
    out = IKOut.model_construct(
        angles_deg=np.degrees(result.q).tolist(),
        raw_angles_deg=np.degrees(result.raw_q).tolist() if body.include_raw else None,
        error_ft=[float(e) if np.isfinite(e) else None for e in error_ft],
        ok=np.asarray(result.ok, dtype=bool).tolist(),
        reason=[str(r) for r in result.reason],
        nearest_ft=np.asarray(result.nearest_ft, dtype=float).tolist(),
        partial=np.asarray(result.partial, dtype=bool).tolist(),
    )
    # Built from the solver's own arrays: serialised directly, not validated again (a batch
    # of 1,000 points is 20,000 angles).
    return Response(out.model_dump_json(), media_type="application/json")
