"""The controller: state, mode, target, joint targets, speed, e-stop and reset.

Reads need a signed-in viewer. Motion commands (mode, target, joints, speed) and reset need
an operator, and get 409 while a browser operator holds control; each goes through
`Station.command` (the role policy and one audit record). The e-stop needs nothing: anyone
may stop the arm at any time, and it is recorded with whatever identity came with it. A
command answers the first state published after it took effect (the next tick).
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Callable
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response
from fastapi.sse import EventSourceResponse, ServerSentEvent

from app.access.roles import Action, allowed
from app.api.convert import state_out, timing_out
from app.api.deps import Actor, StationDep, Watch
from app.api.feed import STREAM_POLL_S
from app.api.problems import problem_responses
from app.api.schemas.requests import JointsIn, ModeIn, SpeedIn, TargetIn
from app.api.schemas.responses import StateOut, TimingOut
from app.errors import ControllerUnavailableError

RIGHTS_PERIOD_S = 1.0
"""How often an event stream checks that its sender may still watch."""

router = APIRouter(tags=["controller"])
reads = APIRouter(dependencies=[Watch], responses=problem_responses(401, 403))
commands = APIRouter(responses=problem_responses(401, 403, 409, 422))


def command_state(
    station: StationDep,
    actor: Actor,
    kind: str,
    params: dict[str, Any],
    command: Callable[[], int],
    *,
    action: Action = "motion",
) -> StateOut:
    """Run `command` (refused while a browser holds control) as `actor`, recorded, and
    answer the first state published after it took effect."""

    def run() -> int:
        station.require_rest_control()
        return command()

    return state_out(station, after_tick=station.command(actor, "rest", kind, action, params, run))


@reads.get("/state", summary="The controller's latest state", response_model=StateOut)
async def get_state(request: Request) -> Response:
    # On the event loop, and serialised once per tick for every client (StateFeed).
    return Response(request.app.state.feed.latest().json, media_type="application/json")


@reads.get(
    "/state/stream",
    summary="Server-sent events: the state at every tick, or at the rate asked for",
    response_class=EventSourceResponse,
    responses={200: {"content": {"text/event-stream": {}}}},
)
async def stream_state(
    request: Request,
    station: StationDep,
    actor: Actor,
    rate_hz: Annotated[
        float, Query(gt=0.0, le=50.0, description="Events a second at most (default 10).")
    ] = 10.0,
) -> AsyncIterator[ServerSentEvent]:
    """Event `state`, data a `StateOut`, id the tick: each new state as soon as it is
    published, at most `rate_hz` a second (every tick at 50 Hz, every fifth at 10 Hz).
    Event `unavailable` (data `{"detail"}`) once when the controller is starting, lost or
    restarting: no state of its is the arm's then; the states follow when it is back. The
    stream ends when the station shuts down, and within a second of its sender's right to
    watch going (a token revoked, a session signed out, a user removed)."""
    feed = request.app.state.feed
    tick_s = 1.0 / station.settings.rate_hz
    # Ticks are `tick_s` apart: half a tick's slack keeps 50 Hz at every tick, not every other.
    spacing_s = max(1.0 / rate_hz, tick_s) - tick_s / 2.0
    last_tick, last_time_s = -1, -math.inf
    checked = time.monotonic()
    unavailable = False
    while not station.closing.is_set():
        if time.monotonic() - checked >= RIGHTS_PERIOD_S:
            checked = time.monotonic()
            actor, _ = station.gate.recheck(actor)
            if not allowed(actor, "watch"):
                return
        try:
            item = await feed.next_after(last_tick, timeout_s=STREAM_POLL_S)
        except ControllerUnavailableError as error:
            # Starting (no state yet), lost or restarting: the stream says so once, and
            # goes on with the states when they come again; it does not fail.
            if not unavailable:
                unavailable = True
                yield ServerSentEvent(data={"detail": str(error)}, event="unavailable")
            await asyncio.sleep(STREAM_POLL_S / 5)
            continue
        unavailable = False
        if item is None:
            continue  # no new state in that time: look again whether the station closes
        last_tick = item.tick
        if item.time_s < last_time_s:
            last_time_s = -math.inf  # a clock that went back (a fake clock restarted)
        if item.time_s - last_time_s >= spacing_s:
            last_time_s = item.time_s
            yield ServerSentEvent(raw_data=item.json.decode(), event="state", id=str(item.tick))


@reads.get(
    "/controller/timing",
    summary="Tick health: periods and computing times of the recent ticks (last minute)",
)
def get_timing(
    station: StationDep,
    since_tick: Annotated[int, Query(ge=0, description="Only ticks after this one.")] = 0,
    samples: Annotated[bool, Query(description="Also every period and duration.")] = False,
) -> TimingOut:
    return timing_out(station, since_tick, samples=samples)


@commands.put("/mode", summary="Switch mode: robotic, teleop or stopped")
def put_mode(station: StationDep, actor: Actor, body: ModeIn) -> StateOut:
    return command_state(
        station, actor, "mode", body.model_dump(), lambda: station.set_mode(body.mode)
    )


@commands.put("/target", summary="Set the TCP target (robotic mode moves there)")
def put_target(station: StationDep, actor: Actor, body: TargetIn) -> StateOut:
    point = (body.x_ft, body.y_ft, body.z_ft)
    return command_state(
        station, actor, "target", body.model_dump(), lambda: station.set_target_ft(point)
    )


@commands.put("/joints", summary="Set joint targets by name, degrees (teleop)")
def put_joints(station: StationDep, actor: Actor, body: JointsIn) -> StateOut:
    return command_state(
        station,
        actor,
        "joints",
        body.model_dump(),
        lambda: station.set_joint_targets_deg(body.angles_deg),
    )


@commands.put("/speed", summary="Set the speed scale (0..1 of the limits)")
def put_speed(station: StationDep, actor: Actor, body: SpeedIn) -> StateOut:
    return command_state(
        station,
        actor,
        "speed",
        body.model_dump(),
        lambda: station.controller.set_speed_scale(body.speed_scale),
    )


@router.post(
    "/estop",
    summary="Software e-stop: decelerate and hold (latched). Open to anyone, never refused",
)
async def post_estop(station: StationDep, actor: Actor) -> StateOut:
    # On the event loop, never queued for a worker thread: the e-stop goes out on its own
    # path (a datagram, no lock) at once, is recorded after; the answer is the first state
    # showing it latched.
    by = actor.user or "someone not signed in"
    tick = station.command(
        actor,
        "rest",
        "estop",
        "estop",
        {"reason": "REST API"},
        lambda: station.controller.estop(reason="REST API", client_id=by),
    )
    state = await station.state_after_async(tick, until=lambda state: state.estopped)
    return state_out(station, state=state)


@commands.post("/reset", summary="Clear the e-stop and faults (does not restart motion)")
def post_reset(station: StationDep, actor: Actor) -> StateOut:
    return command_state(
        station, actor, "reset", {}, lambda: station.controller.reset(), action="reset"
    )


router.include_router(reads)
router.include_router(commands)
