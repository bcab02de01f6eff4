"""The tank's contents: the world model the station runs (`emma serve --world`)."""

from __future__ import annotations

from dataclasses import asdict

from fastapi import APIRouter

from app.api.deps import StationDep, Watch
from app.api.problems import problem_responses
from app.api.schemas.responses import BoxOut, CylinderOut, WasteOut, WorldOut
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
