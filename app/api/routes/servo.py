"""Servo jogging: the TCP pushed along by a stream of velocities (robotic mode).

    WS   /servo             one JSON `ServoIn` per message at the input's rate (a jog pad,
                            a joystick); each is answered with the jog's state (`ServoReply`)
                            or a problem (`{"status", "type", "title", "detail"}`)
    POST /servo             one `ServoIn` (scripts): answered with the state after it

A command holds for `servo_timeout_s` (0.2 s): send it again to keep moving; zeros let go,
and so does a closed websocket. The websocket has the UI's rules: a signed-in operator,
the page's own origin (the middleware refuses another site's before the upgrade) and
control: with `?page=<the page's token>` it is that browser page's jog pad and needs the
page to hold control; without, it is a script's and is refused while a browser holds
control, like every REST motion command. Every message is checked against the sender's
rights as they stand now (a revoked right refuses the next message and lets go of the
jog); the audit trail gets one record per jog (`app.jogs`).
"""

from __future__ import annotations

import itertools
import json
from typing import Any

import anyio.to_thread
from fastapi import APIRouter, WebSocket
from pydantic import ValidationError

from app.access.roles import Identity, refusal
from app.access.web import identity_of
from app.api.convert import servo_out, state_out
from app.api.deps import Actor, StationDep
from app.api.problems import TYPE_PREFIX, problem_of, problem_responses
from app.api.schemas.requests import ServoIn
from app.api.schemas.responses import Response, ServoOut, StateOut
from app.errors import ControlNeededError, StationError
from emma.errors import EmmaError

router = APIRouter(tags=["controller"])

_sockets = itertools.count(1)


class ServoReply(Response):
    """The answer to one websocket message: the jog it belongs to and its state."""

    jog: int
    tick: int
    servo: ServoOut | None


@router.post(
    "/servo",
    summary="One servo command of a jog: the TCP's velocity for the next 0.2 s (robotic mode)",
    responses=problem_responses(401, 403, 409, 422, 503),
)
def post_servo(station: StationDep, actor: Actor, body: ServoIn) -> StateOut:
    """Send it again within 0.2 s to keep moving (`StationClient.jog` does, for as long
    as it is held); zeros let go. Refused while a browser operator holds control.

    The same commands stream over the websocket `WS /api/v1/servo`: one `ServoIn` as JSON
    text per message at the input's rate, each answered with `{"jog", "tick", "servo"}`
    (`servo` as in the state) or a problem `{"status", "type", "title", "detail"}`;
    closing the socket lets go at once. It needs an operator and the station's own origin
    (refused before the upgrade, close code 1008, otherwise); with `?page=<token>` it is
    the UI page's jog pad and needs that page to hold control, without it a script's,
    refused while a browser holds control. The gripper's pitch and roll are not servoed:
    the table IK answers the TCP's position, the wrist's angles are part of its answer."""
    answer = station.servo(
        actor,
        "rest",
        f"rest:{actor.key()}",
        body.velocity_ft_s,
        frame=body.frame,
        gripper_deg_s=body.gripper_deg_s,
        check=station.require_rest_control,
    )
    return state_out(station, after_tick=answer.tick)


@router.websocket("/servo")
async def servo_socket(websocket: WebSocket, page: str | None = None) -> None:
    station = websocket.app.state.station
    identity = identity_of(websocket)
    why = refusal(identity, "motion")
    client_id: str | None = None
    if why is None and page is not None:
        ui = getattr(websocket.app.state, "ui", None)
        client_id = None if ui is None else ui.page_operator(page, identity)
        if client_id is None:
            why = "this page's jog pad is not connected to the station's UI: reload the page"
    if why is not None:
        # Refused before the upgrade: the client gets a 403 and no message.
        await websocket.close(code=1008, reason=why.encode()[:120].decode(errors="ignore"))
        return
    await websocket.accept()
    sender = f"page:{page}" if page is not None else f"ws:{next(_sockets)}:{identity.key()}"
    try:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            text = message.get("text")
            if text is None:
                text = (message.get("bytes") or b"").decode("utf-8", errors="replace")
            await websocket.send_text(
                await anyio.to_thread.run_sync(_one, station, identity, sender, client_id, text)
            )
    finally:
        await anyio.to_thread.run_sync(station.let_go, sender, client_id)


def _one(station: Any, identity: Identity, sender: str, client_id: str | None, text: str) -> str:
    """One websocket message: the command, then its answer as JSON text."""
    try:
        body = ServoIn.model_validate_json(text)
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(str(part) for part in first.get("loc", ())) or "message"
        return _problem(
            422,
            "validation-error",
            "Invalid servo command",
            f"{where}: {first.get('msg')}; a message is "
            '{"velocity_ft_s": [x, y, z], "frame": "tank" | "tool" | "cylindrical", '
            '"gripper_deg_s": rate}',
        )

    def page_holds_control() -> None:
        holder = station.controller.operator
        if holder != client_id:
            raise ControlNeededError(
                "jogging from this page needs control: take control first"
                + ("" if holder is None else f" ({holder} holds it)")
            )

    try:
        answer = station.servo(
            identity,
            "ui" if client_id is not None else "rest",
            sender,
            body.velocity_ft_s,
            frame=body.frame,
            gripper_deg_s=body.gripper_deg_s,
            client_id=client_id,
            check=station.require_rest_control if client_id is None else page_holds_control,
        )
    except (EmmaError, StationError) as error:
        status, slug, title = problem_of(error)
        return _problem(status, slug, title, str(error))
    state = station.controller.state
    return ServoReply(jog=answer.jog, tick=answer.tick, servo=servo_out(state)).model_dump_json()


def _problem(status: int, slug: str, title: str, detail: str) -> str:
    return json.dumps(
        {"status": status, "type": TYPE_PREFIX + slug, "title": title, "detail": detail}
    )
