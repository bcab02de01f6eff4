"""The tank's contents: the world model the station runs (`emma serve --world`)."""

from __future__ import annotations

from dataclasses import asdict

from fastapi import APIRouter, Response, status

from app.api.deps import Actor, ObjectName, StationDep, Watch
from app.api.problems import problem_responses
from app.api.routes.control import command_state
from app.api.schemas.requests import BoxIn, ObjectIn, SweepIn
from app.api.schemas.responses import (
    BoxOut,
    CylinderOut,
    StateOut,
    SweepOut,
    TableImpactOut,
    WasteOut,
    WorldChangeOut,
    WorldOut,
    WorldRevisionOut,
)
from app.worlds import WorldChange, object_params
from emma.arm.tank import Box, Cylinder, Obstacle
from emma.motion.sweep import SweepPlan

router = APIRouter(tags=["world"], dependencies=[Watch], responses=problem_responses(401, 403))
tasks = APIRouter(tags=["tasks"], responses=problem_responses(401, 403, 409, 422))
"""Running tasks: motion commands (an operator; 409 while a browser holds control)."""


def object_out(o: Obstacle) -> CylinderOut | BoxOut:
    return BoxOut(**asdict(o)) if isinstance(o, Box) else CylinderOut(**asdict(o))


@router.get("/world", summary="The tank's contents: objects and the waste surface")
def get_world(station: StationDep) -> WorldOut:
    world = station.world
    waste = None if world.waste is None else WasteOut(**world.waste.describe())  # type: ignore[arg-type]
    return WorldOut(
        name=world.name,
        revision=world.revision,
        hash=world.hash,
        description=world.description,
        objects=[object_out(o) for o in world.objects],
        waste=waste,
        active_table_fits=station.table_fits,
    )


@router.get(
    "/world/objects/{name}",
    summary="One object of the world",
    responses=problem_responses(404, 422),
)
def get_object(station: StationDep, name: ObjectName) -> CylinderOut | BoxOut:
    return object_out(station.object(name))


def change_out(station: StationDep, change: WorldChange, name: str) -> WorldChangeOut:
    world = change.world
    impact = change.impact
    described = impact.describe() if impact is not None else {}
    present = {o.name: o for o in world.objects}.get(name)
    return WorldChangeOut(
        object=None if present is None else object_out(present),
        created=change.created,
        world=WorldRevisionOut(name=world.name, revision=world.revision, hash=world.hash),
        table=TableImpactOut(
            name=station.active_table.name,
            fits=change.table_fits,
            nodes_reached=int(described.get("nodes_reached", 0)),
            nodes_invalidated=int(described.get("nodes_invalidated", 0)),
            share=float(described.get("share", 0.0)),
        ),
        saved_to=str(change.saved_to),
    )


_EDIT = (
    " (engineer; 409 unless the arm is stopped at rest, or when the object would come "
    "within the legal clearance of the arm where it stands)"
)


@router.put(
    "/world/objects/{name}",
    summary="Add, move or resize an object" + _EDIT,
    responses={
        201: {"description": "The object was added.", "model": WorldChangeOut},
        **problem_responses(409, 422),
    },
)
def put_object(
    station: StationDep, actor: Actor, name: ObjectName, body: ObjectIn, response: Response
) -> WorldChangeOut:
    obstacle: Obstacle = (
        Box(name, tuple(body.center_ft), tuple(body.size_ft), body.yaw_deg)  # type: ignore[arg-type]
        if isinstance(body, BoxIn)
        else Cylinder(name, tuple(body.start_ft), tuple(body.end_ft), body.radius_ft)  # type: ignore[arg-type]
    )

    def run() -> WorldChange:
        station.require_rest_control()
        return station.put_object(obstacle)

    change = station.command(
        actor, "rest", "world", "world", {"name": name, **object_params(obstacle)}, run
    )
    if change.created:
        response.status_code = status.HTTP_201_CREATED
    return change_out(station, change, name)


@router.delete(
    "/world/objects/{name}",
    summary="Remove an object" + _EDIT,
    responses=problem_responses(404, 409, 422),
)
def delete_object(station: StationDep, actor: Actor, name: ObjectName) -> WorldChangeOut:

    def run() -> WorldChange:
        station.require_rest_control()
        return station.delete_object(name)

    change = station.command(actor, "rest", "world", "world", {"name": name, "removed": True}, run)
    return change_out(station, change, name)


@router.post(
    "/tasks/sweep",
    summary="Plan a sweep over the waste: its raster path, length, duration, coverage (no motion)",
    responses=problem_responses(401, 403, 409, 422),
)
def plan_sweep_route(station: StationDep, body: SweepIn) -> SweepOut:
    plan = _sweep_plan(station, body)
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
        gripper_down_deg=list(plan.gripper_down_deg),
        path_ft=plan.points_ft.tolist(),
    )


def _sweep_plan(station: StationDep, body: SweepIn) -> SweepPlan:
    r = body.region
    region = (r.x_min_ft, r.x_max_ft, r.y_min_ft, r.y_max_ft)
    return station.plan_sweep(region, body.spacing_ft, body.standoff_ft)


@tasks.post(
    "/tasks/sweep/start",
    summary="Plan a sweep and run it (robotic mode): an approach to its first point, then "
    "the raster under every limit",
)
def start_sweep(station: StationDep, actor: Actor, body: SweepIn) -> StateOut:
    def run() -> int:
        return station.controller.start_sweep(_sweep_plan(station, body).points_ft)

    return command_state(station, actor, "sweep", body.model_dump(), run)


@tasks.post("/tasks/current/pause", summary="Pause the running task: it rests on its path")
def pause_task(station: StationDep, actor: Actor) -> StateOut:
    return command_state(station, actor, "task-pause", {}, station.controller.pause_task)


@tasks.post("/tasks/current/resume", summary="Resume the paused task from where it rests")
def resume_task(station: StationDep, actor: Actor) -> StateOut:
    return command_state(station, actor, "task-resume", {}, station.controller.resume_task)


@tasks.post(
    "/tasks/current/cancel",
    summary="Stop the running task: it slows down along its path and robotic mode holds",
)
def cancel_task(station: StationDep, actor: Actor) -> StateOut:
    return command_state(station, actor, "task-cancel", {}, station.controller.cancel_task)


router.include_router(tasks)
