"""Health: is the station up, and where its parts are."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.convert import station_version
from app.api.deps import StationDep
from app.api.schemas.responses import HealthOut

router = APIRouter(tags=["station"])


@router.get("/health", summary="The station is up")
def health(station: StationDep) -> HealthOut:
    return HealthOut(
        version=station_version(),
        controller_running=station.controller_running,
        active_table=station.active_table.name,
        jobs_running=station.jobs.running_count,
        ui_url=station.ui_url,
    )
