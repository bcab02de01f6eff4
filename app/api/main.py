"""The station's one web app: REST under /api/v1, the 3-D UI at /, sign-in, the page.

Everything is served from one origin (one port). `GateMiddleware` runs first on every
request and websocket: Host and Origin checks, then the sender's identity; the routes
apply the role policy to it.

    /                 the 3-D UI (viser's page; its websocket is proxied to viser)
    /login, /logout   sign in (form, the printed one-time URL) and out
    /station          the tables and jobs page
    /api/v1/...       REST; /docs and /openapi.json its description
"""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator
from pathlib import Path

from fastapi import APIRouter, FastAPI, Request
from fastapi.responses import FileResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline

from app.access.web import GateMiddleware, identity_of
from app.api import session
from app.api.bodies import BodyGuard, DocsPolicy
from app.api.convert import API_PREFIX, station_version
from app.api.feed import StateFeed
from app.api.openapi import complete_openapi
from app.api.problems import install_problem_handlers
from app.api.routes import (
    access,
    control,
    health,
    ik,
    jobs,
    recordings,
    robot,
    servo,
    tables,
    world,
)
from app.station import Station

STATIC_DIR = Path(__file__).resolve().parent.parent.parent / "static"


def create_app(station: Station, *, ui: bool = True) -> FastAPI:
    """The web app of `station`. The caller starts and closes the station, and sets
    `app.state.ui` once the UI runs (until then `/` says the station is starting).
    ui: serve the 3-D UI at `/` (False: `/` goes to the page)."""
    # /docs and /redoc with their assets served from the station (fastapi-offline): they
    # work on a machine without internet.
    feed = StateFeed(station)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        feed.close()

    app = FastAPIOffline(
        lifespan=lifespan,
        title="EMMA station",
        version=station_version(),
        summary="Control the EMMA arm, query its table IK and train tables.",
        description=(
            "Feet and degrees, the unit in every field name. Errors are RFC 9457 problem "
            "details. Every route needs a signed-in user (a session cookie from /login, or "
            "`Authorization: Bearer <token>` from `emma users token`) with the role it "
            "names, except `POST /estop`, which anyone may send at any time, and "
            "`GET /health`."
        ),
    )
    app.state.station = station
    app.state.ui = None
    app.state.feed = feed
    install_problem_handlers(app)
    api = APIRouter(prefix=API_PREFIX)
    for module in (health, access, robot, world, control, servo, ik, tables, jobs, recordings):
        api.include_router(module.router)
    app.include_router(api)
    app.include_router(session.router)
    if ui:
        from app.ui._gateway import router as ui_router

        app.include_router(ui_router)
    else:

        @app.get("/", include_in_schema=False)
        def root() -> RedirectResponse:
            return RedirectResponse("/station", status_code=303)

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/station", include_in_schema=False)
    def page(request: Request) -> Response:
        if not identity_of(request).signed_in:
            return RedirectResponse("/login?next=/station", status_code=303)
        return FileResponse(STATIC_DIR / "index.html", headers={"Cache-Control": "no-cache"})

    app.openapi = lambda: complete_openapi(app)  # type: ignore[method-assign]
    # Last added runs first: the door, then the body checks, then the routes.
    app.add_middleware(BodyGuard)
    app.add_middleware(DocsPolicy)
    app.add_middleware(GateMiddleware, gate=station.gate)
    return app
