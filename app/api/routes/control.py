"""The controller: state, mode, target, joint targets, speed, e-stop and reset.

Motion commands (mode, target, joints, speed, reset) need the API key when one is set and
get 409 while a browser operator holds control. The e-stop needs neither: anyone may stop
the arm at any time. A command answers the first state published after it (the next tick).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

from fastapi import APIRouter, Query

from app.api.convert import state_out, timing_out
from app.api.deps import RestControl, StationDep, WriteAccess
from app.api.problems import problem_responses
from app.api.schemas.requests import JointsIn, ModeIn, SpeedIn, TargetIn
from app.api.schemas.responses import StateOut, TimingOut

router = APIRouter(tags=["controller"])
motion = APIRouter(
    dependencies=[WriteAccess, RestControl], responses=problem_responses(401, 403, 409, 422)
)


def _command(station: StationDep, command: Callable[[], int]) -> StateOut:
    """Run `command` (it returns the controller's tick when it took effect) and answer the
    first state published after it."""
    return state_out(station, after_tick=command())


@router.get("/state", summary="The controller's latest state")
async def get_state(station: StationDep) -> StateOut:
    # On the event loop: a read of the latest state needs no worker thread.
    return state_out(station)


@router.get(
    "/controller/timing",
    summary="Tick health: periods and computing times of the recent ticks (last minute)",
)
def get_timing(
    station: StationDep,
    since_tick: Annotated[int, Query(ge=0, description="Only ticks after this one.")] = 0,
    samples: Annotated[bool, Query(description="Also every period and duration.")] = False,
) -> TimingOut:
    return timing_out(station, since_tick, samples=samples)


@motion.put("/mode", summary="Switch mode: robotic, teleop or stopped")
def put_mode(station: StationDep, body: ModeIn) -> StateOut:
    return _command(station, lambda: station.set_mode(body.mode))


@motion.put("/target", summary="Set the TCP target (robotic mode moves there)")
def put_target(station: StationDep, body: TargetIn) -> StateOut:
    return _command(station, lambda: station.set_target_ft((body.x_ft, body.y_ft, body.z_ft)))


@motion.put("/joints", summary="Set joint targets by name, degrees (teleop)")
def put_joints(station: StationDep, body: JointsIn) -> StateOut:
    return _command(station, lambda: station.set_joint_targets_deg(body.angles_deg))


@motion.put("/speed", summary="Set the speed scale (0..1 of the limits)")
def put_speed(station: StationDep, body: SpeedIn) -> StateOut:
    return _command(station, lambda: station.controller.set_speed_scale(body.speed_scale))


@router.post(
    "/estop",
    summary="Software e-stop: decelerate and hold (latched). No key needed, never refused",
)
async def post_estop(station: StationDep) -> StateOut:
    # On the event loop, never queued for a worker thread: the e-stop goes out on its own
    # path (a datagram, no lock) at once; the answer is the first state showing it latched.
    tick = station.controller.estop(reason="REST API")
    state = await station.state_after_async(tick, until=lambda state: state.estopped)
    return state_out(station, state=state)


@motion.post("/reset", summary="Clear the e-stop and faults (does not restart motion)")
def post_reset(station: StationDep) -> StateOut:
    return _command(station, lambda: station.controller.reset())


router.include_router(motion)
