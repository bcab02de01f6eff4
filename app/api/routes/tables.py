"""Tables: list, metadata and figures, the picture, and the controller's active table."""

from __future__ import annotations

from fastapi import APIRouter, Response

from app.api.convert import table_out, table_url
from app.api.deps import Actor, StationDep, TableNameDep, Watch
from app.api.problems import problem_responses
from app.api.schemas.requests import ActivateTableIn
from app.api.schemas.responses import ActiveTableOut, TableDetailOut, TableOut

router = APIRouter(tags=["tables"], dependencies=[Watch], responses=problem_responses(401, 403))


@router.get("/tables", summary="List the tables")
def list_tables(station: StationDep) -> list[TableOut]:
    return [table_out(station, entry) for entry in station.tables.entries()]


# `{name:path}` so that a name with a slash reaches the name check (422), not a 404.
@router.get(
    "/tables/{name:path}/plot.png",
    summary="Error, penalty and reachability maps of a table",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}}, **problem_responses(404, 422)},
)
def table_plot(station: StationDep, name: TableNameDep) -> Response:
    png = station.tables.plot_png(name)
    return Response(png, media_type="image/png", headers={"Cache-Control": "no-cache"})


@router.get(
    "/tables/{name:path}",
    summary="A table's metadata and figures",
    responses=problem_responses(404, 422),
)
def get_table(station: StationDep, name: TableNameDep) -> TableDetailOut:
    out = table_out(station, station.tables.entry(name), detail=True)
    assert isinstance(out, TableDetailOut)
    return out


@router.get("/controller/table", summary="The active table")
def get_active_table(station: StationDep) -> ActiveTableOut:
    name = station.active_table.name
    return ActiveTableOut(name=name, url=table_url(name))


@router.put(
    "/controller/table",
    summary="Activate a table (engineer; 409 unless the arm is stopped and at rest)",
    responses=problem_responses(404, 409, 422),
)
def activate_table(station: StationDep, actor: Actor, body: ActivateTableIn) -> ActiveTableOut:
    def run() -> str:
        station.require_rest_control()
        return station.activate_table(body.name).name

    name = station.command(actor, "rest", "table", "tables", {"name": body.name}, run)
    return ActiveTableOut(name=name, url=table_url(name))
