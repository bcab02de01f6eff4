"""The tank's contents: the world model the station runs (`emma serve --world`)."""

from __future__ import annotations

from dataclasses import asdict

from fastapi import APIRouter

from app.api.deps import StationDep, Watch
from app.api.problems import problem_responses
from app.api.schemas.requests import SweepIn
from app.api.schemas.responses import BoxOut, CylinderOut, SweepOut, WasteOut, WorldOut
from emma.model import Box
from emma.table import EMPTY_CONTENTS_HASH

router = APIRouter(tags=["world"], dependencies=[Watch], responses=problem_responses(401, 403))


@router.get("/world", summary="The tank's contents: objects and the waste surface")
def get_world(station: StationDep) -> WorldOut:
    world = station.world
    objects: list[CylinderOut | BoxOut] = [
        BoxOut(**asdict(o)) if isinstance(o, Box) else CylinderOut(**asdict(o))
        for o in world.objects
    ]
    waste = None if world.waste is None else WasteOut(**world.waste.describe())  # type: ignore[arg-type]
    table_world = str(station.active_table.table.meta.get("world_hash", EMPTY_CONTENTS_HASH))
    return WorldOut(
        name=world.name,
        revision=world.revision,
        hash=world.hash,
        description=world.description,
        objects=objects,
        waste=waste,
        active_table_fits=table_world in (None, world.hash)
        if world.is_empty
        else table_world == world.hash,
    )


@router.post(
    "/tasks/sweep",
    summary="Plan a sweep over the waste: its raster path, length, duration, coverage (no motion)",
    responses=problem_responses(401, 403, 422),
)
def plan_sweep_route(station: StationDep, body: SweepIn) -> SweepOut:
    from emma.sweep import plan_sweep

    r = body.region
    plan = plan_sweep(
        station.active_table.ik,
        (r.x_min_ft, r.x_max_ft, r.y_min_ft, r.y_max_ft),
        spacing_ft=body.spacing_ft,
        standoff_ft=body.standoff_ft,
    )
    return SweepOut(
        region_ft=list(plan.region_ft),
        spacing_ft=plan.spacing_ft,
        standoff_ft=plan.standoff_ft,
        lines=plan.lines,
        points=len(plan.points_ft),
        length_ft=plan.length_ft,
        duration_s=plan.duration_s,
        coverage=plan.coverage,
        skipped_ft=plan.skipped_ft,
        path_ft=plan.points_ft.tolist(),
    )
