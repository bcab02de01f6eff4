"""What a browser's panel asks of the station: control, modes, stops, joints, the target,
views, tables, jobs, and the tank's contents; each checked against the sender's rights
(`StationUi.attempt`) and answered with what went wrong, or None.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from app.errors import ControlRequestError
from app.ui import _view
from app.ui._view import Mode
from app.worlds import object_params
from emma.arm.spec import INDEPENDENT_JOINT_NAMES

if TYPE_CHECKING:
    from app.ui._server import StationUi
    from app.worlds import WorldChange
    from emma.arm.tank import Obstacle
    from emma.motion.sweep import SweepPlan

from app.ui._adapters import step_point

OPERATOR_PREFIX = "browser-"


def operator_id(client_id: int) -> str:
    """The operator id the controller sees for viser client `client_id`."""
    return f"{OPERATOR_PREFIX}{client_id}"


class _Commands:
    """The panel's `Commands`: each browser action through the station's objects."""

    def __init__(self, ui: StationUi) -> None:
        self._ui = ui
        self._controller = ui._controller

    def _control(self, client_id: int, kind: str, act: Callable[[str], str | None]) -> str | None:
        """A control request by browser `client_id` (operators and up), recorded."""

        def run() -> None:
            message = act(operator_id(client_id))
            if message is not None:
                raise ControlRequestError(message)

        return self._ui.attempt(client_id, kind, "control", {}, run)

    def take_control(self, client_id: int) -> str | None:
        """Take free control, or ask the holder (whose panel then shows the request)."""
        me = operator_id(client_id)
        asked = self._ui._holder() not in (None, me)
        message = self._control(
            client_id, "control-request" if asked else "control-take", self._ui.requests.take
        )
        holder = self._ui._holder()
        if message is None and holder not in (None, me):
            session = self._ui._session_of(holder)
            if session is not None:
                session.panel.tell(
                    f"{me} asks for control",
                    "Release control to hand it over, or decline the request.",
                )
        self._ui._changed_hands()
        return message

    def withdraw_request(self, client_id: int) -> str | None:
        message = self._control(
            client_id, "control-withdraw", lambda me: self._ui.requests.withdraw(me)
        )
        self._ui._changed_hands()
        return message

    def release_control(self, client_id: int) -> str | None:
        """Let go of control; the oldest browser that asked for it takes over."""
        me = operator_id(client_id)
        handovers: list[Any] = []

        def release(me: str) -> None:
            handovers.append(self._ui.requests.release(me))

        message = self._control(client_id, "control-release", release)
        if message is not None:
            return message
        handover = handovers[0]
        if handover.to is not None:
            session = self._ui._session_of(handover.to)
            if session is not None:
                session.panel.tell("You hold control", f"{me} handed control to you.")
        self._ui._changed_hands()
        return None

    def decline_requests(self, client_id: int) -> str | None:
        me = operator_id(client_id)
        asking = self._ui.requests.asking()
        message = self._control(client_id, "control-decline", self._ui.requests.decline)
        if message is None:
            for requester in asking:
                session = self._ui._session_of(requester)
                if session is not None:
                    session.panel.tell("Request declined", f"{me} keeps control.")
        self._ui._changed_hands()
        return message

    def set_mode(self, client_id: int, mode: Mode) -> str | None:
        return self._ui._commands_call(
            client_id,
            "mode",
            "motion",
            {"mode": mode},
            lambda me: self._controller.set_mode(mode, client_id=me),
        )

    def estop(self, client_id: int) -> str | None:
        # The e-stop is accepted from anyone, always (recorded after it went out).
        identity = self._ui.identity_of(client_id)
        by = operator_id(client_id) + (f" ({identity.user})" if identity.user else "")
        return self._ui.attempt(
            client_id,
            "estop",
            "estop",
            {"reason": "UI button"},
            lambda: self._controller.estop("UI button", client_id=by),
        )

    def reset(self, client_id: int) -> str | None:
        return self._ui._commands_call(
            client_id, "reset", "reset", {}, lambda me: self._controller.reset(client_id=me)
        )

    def set_speed_scale(self, client_id: int, scale: float) -> str | None:
        return self._ui._commands_call(
            client_id,
            "speed",
            "motion",
            {"speed_scale": float(scale)},
            lambda me: self._controller.set_speed_scale(float(scale), client_id=me),
        )

    def set_joint_target(self, client_id: int, joint: int, angle_deg: float) -> str | None:
        # One joint by name: the controller keeps the others' targets. A large move (a
        # slip of the slider) waits for Go.
        name = INDEPENDENT_JOINT_NAMES[joint]
        return self._ui._joint_move(client_id, {name: float(np.radians(angle_deg))})

    def step_joint(self, client_id: int, joint: int, step_deg: float) -> str | None:
        """Move joint `joint`'s target by `step_deg` from where it is now (within limits)."""
        name = INDEPENDENT_JOINT_NAMES[joint]
        current = float(self._ui._latest.joint_targets[joint])
        lower, upper = (
            self._ui._model.independent_lower[joint],
            self._ui._model.independent_upper[joint],
        )
        target = float(np.clip(current + math.radians(step_deg), lower, upper))
        message = self._ui._joint_move(client_id, {name: target})
        # The stepping tab's own slider and number box show the new target too (they are
        # left alone only while a person drags them).
        self._ui._resync_sliders()
        return message

    def step_target(self, client_id: int, axis: str, step_ft: float) -> str | None:
        """Move the robotic target by `step_ft` along `axis` (x, y, z, radial, or along
        the arc round the mast at the TCP's radius), from the target or the TCP."""
        state = self._ui._latest
        base = np.asarray(
            state.target_ft
            if state.path_ft is not None and state.target_ft is not None
            else state.tcp_commanded_ft,
            dtype=float,
        )
        point = step_point(base, axis, step_ft)
        me = operator_id(client_id)
        if abs(step_ft) > self._ui._station.settings.confirm_distance_ft:
            return self._ui._preview_target(point, me)
        return self._ui._commands_call(
            client_id,
            "target",
            "motion",
            {
                "x_ft": point[0],
                "y_ft": point[1],
                "z_ft": point[2],
                "step": f"{axis} {step_ft:+g} ft",
            },
            lambda me: self._ui._send_target(point, me),
        )

    def go(self, client_id: int) -> str | None:
        return self._ui._go(client_id)

    def cancel(self, client_id: int) -> str | None:
        return self._ui._cancel(client_id)

    def set_view(self, client_id: int, view: str) -> str | None:
        return self._ui.set_view(client_id, view)

    def set_gripper_camera(self, client_id: int, on: bool) -> str | None:
        return self._ui.set_gripper_camera(client_id, on)

    def activate_table(self, client_id: int, name: str) -> str | None:
        return self._ui._commands_call(
            client_id,
            "table",
            "tables",
            {"name": name},
            lambda me: self._ui._station.activate_table(name),
        )

    def start_training(self, client_id: int, spec: dict[str, Any]) -> str | None:
        return self._ui._commands_call(
            client_id, "training", "training", spec, lambda me: self._ui._station.jobs.submit(spec)
        )

    def cancel_job(self, client_id: int, job_id: str) -> str | None:
        # The REST API's runner and rules: queued -> cancelled at once, running -> the
        # trainer's cancel poll, finished -> refused with the reason.
        return self._ui._commands_call(
            client_id,
            "cancel",
            "training",
            {"job": job_id},
            lambda me: self._ui._station.jobs.cancel(job_id),
        )

    def set_node_view(self, *, visible: bool, coloring: str) -> None:
        self._ui.scene.set_nodes_visible(visible)
        self._ui.scene.set_node_coloring("penalty" if coloring == "penalty" else "error")


class _WorldCommands:
    """The Tank contents and Sweep folders' commands, through the station's one door."""

    def __init__(self, ui: StationUi) -> None:
        self._ui = ui

    def _tell(self, client_id: int, title: str, text: str) -> None:
        with self._ui._lock:
            session = self._ui._sessions.get(client_id)
        if session is not None:
            session.panel.tell(title, text)

    def _edit(
        self, client_id: int, params: dict[str, Any], edit: Callable[[], WorldChange]
    ) -> str | None:
        changes: list[WorldChange] = []
        message = self._ui._commands_call(
            client_id, "world", "world", params, lambda me: changes.append(edit())
        )
        if message is None and changes:
            self._tell(
                client_id, "World changed", _view.world_change_text(changes[0], params["name"])
            )
        return message

    def put_object(self, client_id: int, obstacle: Obstacle) -> str | None:
        params = {"name": obstacle.name, **object_params(obstacle)}
        return self._edit(client_id, params, lambda: self._ui._station.put_object(obstacle))

    def delete_object(self, client_id: int, name: str) -> str | None:
        params = {"name": name, "removed": True}
        return self._edit(client_id, params, lambda: self._ui._station.delete_object(name))

    def plan_sweep(
        self, client_id: int, region: tuple[float, ...], spacing: float, standoff: float
    ) -> SweepPlan | str:
        try:
            return self._ui._station.plan_sweep(region, spacing, standoff)  # type: ignore[arg-type]
        except Exception as error:  # the planner's and the station's errors say what is wrong
            return str(error) or type(error).__name__

    def start_sweep(
        self, client_id: int, region: tuple[float, ...], spacing: float, standoff: float
    ) -> str | None:
        plan = self.plan_sweep(client_id, region, spacing, standoff)
        if isinstance(plan, str):
            return plan
        params = {"region_ft": list(region), "spacing_ft": spacing, "standoff_ft": standoff}
        controller = self._ui._controller
        return self._ui._commands_call(
            client_id, "sweep", "motion", params,
            lambda me: controller.start_sweep(plan.points_ft, client_id=me),
        )  # fmt: skip

    def task(self, client_id: int, action: str) -> str | None:
        controller = self._ui._controller
        run = {"pause": controller.pause_task, "resume": controller.resume_task,
               "cancel": controller.cancel_task}[action]  # fmt: skip
        return self._ui._commands_call(
            client_id, f"task-{action}", "motion", {}, lambda me: run(client_id=me)
        )
