"""The FastAPI app of a station: routes under /api/v1, problem details, the static page."""

from __future__ import annotations

from pathlib import Path

import anyio
from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from app.api.convert import API_PREFIX, station_version
from app.api.problems import install_problem_handlers
from app.api.routes import control, health, ik, jobs, robot, tables
from app.station import Station

STATIC_DIR = Path(__file__).resolve().parent.parent.parent / "static"


def create_app(station: Station) -> FastAPI:
    """The API and the page for `station`. The caller starts and closes the station."""
    app = FastAPI(
        title="EMMA station",
        version=station_version(),
        summary="Control the EMMA arm, query its table IK and train tables.",
        description=(
            "Feet and degrees, the unit in every field name. Errors are RFC 9457 problem "
            "details. Write routes need `X-API-Key` when the station has a key, except "
            "`POST /estop`, which anyone may send at any time."
        ),
    )
    app.state.station = station
    app.state.ik_limiter = anyio.CapacityLimiter(station.settings.ik_concurrency)
    install_problem_handlers(app)
    api = APIRouter(prefix=API_PREFIX)
    for module in (health, robot, control, ik, tables, jobs):
        api.include_router(module.router)
    app.include_router(api)
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html", headers={"Cache-Control": "no-cache"})

    return app
