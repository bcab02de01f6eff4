"""Health: is the station up and ready, and how its controller process is."""

from __future__ import annotations

import dataclasses

from fastapi import APIRouter

from app.api.convert import drive_out, station_version
from app.api.deps import StationDep
from app.api.schemas.responses import ControllerHealthOut, HealthOut

router = APIRouter(tags=["station"])


@router.get("/health", summary="The station is up; ready once its kernels are compiled")
def health(station: StationDep) -> HealthOut:
    controller = station.controller_health()
    return HealthOut(
        status=station.status,
        problems=station.problems(),
        version=station_version(),
        controller_running=station.controller_running,
        controller=ControllerHealthOut(**dataclasses.asdict(controller)),
        web_warm_up_s=station.warm_up_s,
        active_table=station.active_table.name,
        jobs_running=station.jobs.running_count,
        ui_url=station.ui_url,
        drive=station.settings.drive_config.describe(),
        drive_state=drive_out(state) if (state := station.latest_state()) else None,
    )
