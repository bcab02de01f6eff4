"""One browser's control panel: mode, e-stop, speed, joint sliders, read-outs, tables, jobs.

Each browser gets its own panel (`client.gui`), so a watcher's controls can be disabled
while the operator's are live. The panel only turns clicks into `Commands` calls and
draws `StationView`s; who may command is decided by `Commands` (the station's rules).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import viser

from app.access.roles import ANONYMOUS, Identity, allowed
from app.scene.palette import (
    STATUS_LIMITED,
    STATUS_OK,
    STATUS_STOPPED,
    UNREACHED,
    ramp_css,
)
from app.ui._view import MODES, JobView, Mode, StationView, format_length, format_point
from emma.arm.model import Model
from emma.arm.spec import INDEPENDENT_JOINT_NAMES
from emma.tables.grid import DEFAULT_PLANE_X_FT, DEFAULT_PLANE_Z_FT

ESTOP_LABEL = "E-STOP"
RESET_LABEL = "Reset stop"
TAKE_LABEL = "Take control"
ASK_LABEL = "Ask for control"
WITHDRAW_LABEL = "Withdraw request"
RELEASE_LABEL = "Release control"
DECLINE_LABEL = "Decline request"
MODE_LABEL = "Mode"
SPEED_LABEL = "Speed scale"
NODE_COLOR_LABEL = "Colour nodes by"
SHOW_NODES_LABEL = "Show grid nodes"
TABLE_PICK_LABEL = "Table"
ACTIVATE_LABEL = "Activate table"
TRAIN_LABEL = "Start training"
RETRAIN = "retrain the active table"
"""The training grid choice that retrains the active (volume) table for the world."""
CANCEL_JOB_PREFIX = "Cancel job "
DRAG_LABEL = "Gizmo"
FOLLOW_LIVE, PREVIEW = "Follow live", "Preview"
GO_LABEL, CANCEL_LABEL = "Go", "Cancel"
JOINT_STEP_LABEL = "Joint step"
JOINT_STEPS_DEG = {"0.1 deg": 0.1, "1 deg": 1.0, "5 deg": 5.0}
TCP_STEP_LABEL = "TCP step"
TCP_STEPS_FT = {"1 in": 1.0 / 12.0, "6 in": 0.5, "1 ft": 1.0, "3 ft": 3.0}
TCP_AXES = ("x", "y", "z", "radial", "around the mast")
VIEWS = ("Overview", "Top", "Side-on", "Gripper close-up")
CAMERA_LABEL = "Gripper camera"


def step_label(name: str) -> str:
    """The label of the step buttons of joint or TCP axis `name`."""
    return f"{name} step"


def cancel_job_label(name: str) -> str:
    """The label of the cancel button of the job that trains table `name`."""
    return f"{CANCEL_JOB_PREFIX}{name}"


class Commands(Protocol):
    """What a panel asks of the station, on behalf of one browser (`client_id`).

    Each returns None when done, or a sentence that says why not (shown to the user).
    """

    def take_control(self, client_id: int) -> str | None: ...
    def withdraw_request(self, client_id: int) -> str | None: ...
    def release_control(self, client_id: int) -> str | None: ...
    def decline_requests(self, client_id: int) -> str | None: ...
    def set_mode(self, client_id: int, mode: Mode) -> str | None: ...
    def estop(self, client_id: int) -> str | None: ...
    def reset(self, client_id: int) -> str | None: ...
    def set_speed_scale(self, client_id: int, scale: float) -> str | None: ...
    def set_joint_target(self, client_id: int, joint: int, angle_deg: float) -> str | None: ...
    def activate_table(self, client_id: int, name: str) -> str | None: ...
    def start_training(self, client_id: int, spec: dict[str, Any]) -> str | None: ...
    def cancel_job(self, client_id: int, job_id: str) -> str | None: ...
    def set_node_view(self, *, visible: bool, coloring: str) -> None: ...
    def go(self, client_id: int) -> str | None: ...
    def cancel(self, client_id: int) -> str | None: ...
    def step_joint(self, client_id: int, joint: int, step_deg: float) -> str | None: ...
    def step_target(self, client_id: int, axis: str, step_ft: float) -> str | None: ...
    def set_view(self, client_id: int, view: str) -> str | None: ...
    def set_gripper_camera(self, client_id: int, on: bool) -> str | None: ...


def joint_label(index: int) -> str:
    """The slider label of independent joint `index`: its name and unit."""
    return f"{INDEPENDENT_JOINT_NAMES[index]} (deg)"


class _JobRow:
    """One job in the training panel: its words, and while it is active a progress bar and
    a cancel button."""

    def __init__(self, text: Any, bar: Any | None, cancel: Any | None) -> None:
        self.text = text
        self.bar = bar
        self.cancel = cancel

    def remove(self) -> None:
        for handle in (self.text, self.bar, self.cancel):
            if handle is not None:
                handle.remove()


class OperatorPanel:
    """The GUI of one browser. `refresh(view)` redraws it; only changes are sent.

    me: the operator id of this browser (how the controller and the view name it).
    identity: who is signed in here; controls their role does not allow stay disabled.
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        model: Model,
        commands: Commands,
        *,
        me: str,
        identity: Identity = ANONYMOUS,
    ) -> None:
        self._client = client
        self._commands = commands
        self.me = me
        self.identity = identity
        self._may_command = allowed(identity, "motion")
        self._may_engineer = allowed(identity, "training")
        self._is_holder = False
        self._table_name = ""
        self._last_mode: Mode | None = None
        gui = client.gui

        self.status = gui.add_html("", order=0)
        # A command that waits for Go sits right under the banner, at the panel's top,
        # not down among the controls where it could be out of view.
        self.pending_text = gui.add_markdown("", visible=False, order=0.2)
        self.go = gui.add_button(GO_LABEL, color="green", visible=False, order=0.3)
        self.cancel = gui.add_button(CANCEL_LABEL, visible=False, order=0.4)
        with gui.add_folder("Control", order=1):
            self.who = gui.add_markdown(who_markdown(identity))
            self.control_text = gui.add_markdown("")
            self.take = gui.add_button(TAKE_LABEL, icon=viser.Icon.HAND_STOP)
            self.withdraw = gui.add_button(WITHDRAW_LABEL, visible=False)
            self.release = gui.add_button(RELEASE_LABEL, visible=False)
            self.decline = gui.add_button(DECLINE_LABEL, visible=False)
            self.estop = gui.add_button(
                ESTOP_LABEL, color="red", icon=viser.Icon.ALERT_OCTAGON, hint="Latched stop"
            )
            self.reset = gui.add_button(RESET_LABEL, disabled=True)
            self.mode = gui.add_dropdown(MODE_LABEL, MODES, initial_value="stopped")
            self.speed = gui.add_slider(
                SPEED_LABEL, min=0.05, max=1.0, step=0.05, initial_value=1.0
            )
            self.drag_mode = gui.add_dropdown(
                DRAG_LABEL,
                (FOLLOW_LIVE, PREVIEW),
                initial_value=FOLLOW_LIVE,
                hint="Follow live: the arm follows a short drag; a far target waits for Go. "
                "Preview: every drag waits for Go.",
            )
        with gui.add_folder("Read-outs", order=2):
            self.readout = gui.add_markdown("")
        with gui.add_folder("Joints", order=3):
            self.joint_step = gui.add_dropdown(
                JOINT_STEP_LABEL, tuple(JOINT_STEPS_DEG), initial_value="1 deg"
            )
            self.joint_steps: list[Any] = []
            self.joints: list[viser.GuiSliderHandle[float]] = []
            lower = np.degrees(model.independent_lower)
            upper = np.degrees(model.independent_upper)
            for i in range(len(INDEPENDENT_JOINT_NAMES)):
                slider = gui.add_slider(
                    joint_label(i),
                    min=float(round(lower[i], 3)),
                    max=float(round(upper[i], 3)),
                    step=0.1,
                    initial_value=float(np.clip(0.0, lower[i], upper[i])),
                    disabled=True,
                    hint=f"{lower[i]:.1f} .. {upper[i]:.1f} deg",
                )
                slider.on_update(self._joint_callback(i))
                self.joints.append(slider)
                steps = gui.add_button_group(
                    step_label(INDEPENDENT_JOINT_NAMES[i]), ("-", "+"), visible=False
                )
                steps.on_click(self._joint_step_callback(i))
                self.joint_steps.append(steps)
        with gui.add_folder("Move TCP", order=3.5, expand_by_default=True):
            self.tcp_step = gui.add_dropdown(
                TCP_STEP_LABEL, tuple(TCP_STEPS_FT), initial_value="6 in"
            )
            self.tcp_steps: dict[str, Any] = {}
            for axis in TCP_AXES:
                group = gui.add_button_group(step_label(axis), ("-", "+"), visible=False)
                group.on_click(self._tcp_step_callback(axis))
                self.tcp_steps[axis] = group
        with gui.add_folder("View", order=3.7):
            self.views = gui.add_button_group("Camera", VIEWS)
            self.views.on_click(self._clicked_value(lambda c, v: commands.set_view(c, v)))
            self.gripper_camera = gui.add_checkbox(CAMERA_LABEL, initial_value=False)
            self.camera_note = gui.add_markdown("", visible=False)
            self.gripper_image: Any = None
        with gui.add_folder("Workspace", order=4, expand_by_default=False):
            self.table_text = gui.add_markdown("")
            self.table_pick = gui.add_dropdown(TABLE_PICK_LABEL, ("",), disabled=True)
            self.activate = gui.add_button(ACTIVATE_LABEL, disabled=True)
            self.show_nodes = gui.add_checkbox(SHOW_NODES_LABEL, initial_value=True)
            self.node_color = gui.add_dropdown(
                NODE_COLOR_LABEL, ("error", "penalty"), initial_value="error"
            )
            self.node_legend = gui.add_html(node_legend("error"))
        self._training = gui.add_folder("Training", order=5, expand_by_default=False)
        with self._training:
            self.train_name = gui.add_text("New table name", initial_value="trained-1")
            self.train_kind = gui.add_dropdown(
                "Grid",
                ("plane", "dome", "volume", RETRAIN),
                initial_value="plane",
                hint="volume: a 3-D table for a tank with contents. Retrain the active "
                "table: only the nodes an edit of the world touched (a volume table).",
            )
            self.train_spacing = gui.add_number(
                "Spacing (ft)", initial_value=4.0, min=0.5, step=0.5
            )
            self.train_seed = gui.add_number("Seed", initial_value=0, min=0, step=1)
            self.train = gui.add_button(TRAIN_LABEL, disabled=True)
            self.jobs_text = gui.add_markdown("")
        self.job_rows: dict[str, _JobRow] = {}
        self._job_order = 0.0
        self.audit_text: Any = None
        if allowed(identity, "audit"):
            with gui.add_folder("Audit trail", order=6, expand_by_default=False):
                self.audit_text = gui.add_markdown("No record yet.")

        self.go.on_click(self._clicked(lambda c: commands.go(c)))
        self.cancel.on_click(self._clicked(lambda c: commands.cancel(c)))
        self.gripper_camera.on_update(
            self._changed(lambda c, h: commands.set_gripper_camera(c, bool(h.value)))
        )
        self.take.on_click(self._clicked(lambda c: commands.take_control(c)))
        self.withdraw.on_click(self._clicked(lambda c: commands.withdraw_request(c)))
        self.release.on_click(self._clicked(lambda c: commands.release_control(c)))
        self.decline.on_click(self._clicked(lambda c: commands.decline_requests(c)))
        self.estop.on_click(self._clicked(lambda c: commands.estop(c)))
        self.estop_uuid: str = self.estop._impl.uuid
        """The E-STOP button's id on the wire (the door watches for its presses)."""
        self.reset.on_click(self._clicked(lambda c: commands.reset(c)))
        self.activate.on_click(
            self._clicked(lambda c: commands.activate_table(c, self.table_pick.value))
        )
        self.train.on_click(self._clicked(lambda c: commands.start_training(c, self._job_spec())))
        self.mode.on_update(self._changed(lambda c, h: commands.set_mode(c, h.value)))
        self.speed.on_update(self._changed(lambda c, h: commands.set_speed_scale(c, h.value)))
        self.show_nodes.on_update(self._changed(lambda c, h: self._node_view()))
        self.node_color.on_update(self._changed(lambda c, h: self._node_view()))

    # ------------------------------------------------------------------ callbacks

    def say(self, message: str | None) -> None:
        """Tell this browser why something was not done (a notification)."""
        if message:
            self._client.add_notification("Not done", message, color="red", auto_close_seconds=6.0)

    def tell(self, title: str, message: str) -> None:
        """Tell this browser something that happened to it (a notification)."""
        self._client.add_notification(title, message, color="blue", auto_close_seconds=10.0)

    def _clicked(self, action: Callable[[int], str | None]) -> Callable[[viser.GuiEvent], None]:
        def callback(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self.say(action(event.client.client_id))

        return callback

    def _changed(
        self, action: Callable[[int, Any], str | None]
    ) -> Callable[[viser.GuiEvent], None]:
        # Events without a client are the panel's own refreshes: not commands.
        def callback(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self.say(action(event.client.client_id, event.target))

        return callback

    def _clicked_value(
        self, action: Callable[[int, str], str | None]
    ) -> Callable[[viser.GuiEvent], None]:
        def callback(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self.say(action(event.client.client_id, str(event.target.value)))

        return callback

    def _joint_step_callback(self, joint: int) -> Callable[[viser.GuiEvent], None]:
        def step(client_id: int, button: str) -> str | None:
            size = JOINT_STEPS_DEG[str(self.joint_step.value)]
            return self._commands.step_joint(client_id, joint, size if button == "+" else -size)

        return self._clicked_value(step)

    def _tcp_step_callback(self, axis: str) -> Callable[[viser.GuiEvent], None]:
        def step(client_id: int, button: str) -> str | None:
            size = TCP_STEPS_FT[str(self.tcp_step.value)]
            return self._commands.step_target(client_id, axis, size if button == "+" else -size)

        return self._clicked_value(step)

    @property
    def previews_every_drag(self) -> bool:
        """The operator chose Preview: every gizmo drag waits for Go."""
        return self.drag_mode.value == PREVIEW

    def show_camera_note(self, note: str | None) -> None:
        """Why the gripper camera shows no (new) picture, or None."""
        self.camera_note.visible = note is not None
        if note is not None:
            _assign_content(self.camera_note, note)

    def show_gripper_image(self, image: np.ndarray) -> None:
        """The gripper camera's latest picture (H, W, 3) uint8, under the View folder."""
        self.show_camera_note(None)
        if self.gripper_image is None:
            with self._client.gui.add_folder("Gripper camera view", order=3.8):
                self.gripper_image = self._client.gui.add_image(image, format="jpeg")
        else:
            self.gripper_image.image = image

    def _joint_callback(self, joint: int) -> Callable[[viser.GuiEvent], None]:
        return self._changed(lambda c, h: self._commands.set_joint_target(c, joint, float(h.value)))

    def _node_view(self) -> None:
        self.node_legend.content = node_legend(str(self.node_color.value))
        self._commands.set_node_view(
            visible=bool(self.show_nodes.value), coloring=str(self.node_color.value)
        )
        return None

    def _job_spec(self) -> dict[str, Any]:
        if self.train_kind.value == RETRAIN:
            return {
                "name": self.train_name.value.strip(),
                "from_table": self._table_name,
                "seed": int(self.train_seed.value),
            }
        spacing = float(self.train_spacing.value)
        grid: dict[str, Any] = {"kind": self.train_kind.value, "spacing_ft": spacing}
        if self.train_kind.value == "plane":
            # The default table's section of the tank, at the panel's spacing.
            grid["x_range_ft"] = list(DEFAULT_PLANE_X_FT)
            grid["z_range_ft"] = list(DEFAULT_PLANE_Z_FT)
        return {
            "name": self.train_name.value.strip(),
            "grid": grid,
            "seed": int(self.train_seed.value),
        }

    # ------------------------------------------------------------------ drawing

    def show_audit(self, markdown: str) -> None:
        """The latest audit records, for a role that may read them (else nothing)."""
        if self.audit_text is not None and self.audit_text.content != markdown:
            self.audit_text.content = markdown

    def refresh(self, view: StationView) -> None:
        """Draw `view`; this browser's controls are live while it holds control."""
        is_holder = view.holder == self.me
        self._is_holder = is_holder
        self.status.content = _status_html(view, is_holder=is_holder, may_command=self._may_command)
        self.control_text.content = control_markdown(view, self.me)
        asked = self.me in view.asking
        self.take.visible = not is_holder and not asked
        self.take.disabled = not self._may_command
        self.take.label = TAKE_LABEL if view.holder is None else ASK_LABEL
        self.withdraw.visible = asked and not is_holder
        self.release.visible = is_holder
        self.decline.visible = is_holder and bool(view.asking)
        live = is_holder and self._may_command
        self.mode.disabled = not live
        self.speed.disabled = not live
        # A latched e-stop or a fault (following error) is cleared here; motion then waits
        # for the next command.
        self.reset.disabled = not (live and (view.estopped or view.fault is not None))
        mine = view.pending_owner == self.me and view.pending_text is not None
        self.pending_text.visible = self.go.visible = self.cancel.visible = mine
        if mine:
            _assign_content(self.pending_text, f"**Waits for Go:** {view.pending_text}")
        robotic = view.mode == "robotic"
        self.drag_mode.disabled = not (live and robotic)
        # viser's button groups cannot be disabled: they show only where they would act
        # (the commands are refused elsewhere anyway).
        for group in self.tcp_steps.values():
            group.visible = live and robotic
        _assign(self.mode, view.mode)
        _assign(self.speed, float(round(view.speed_scale, 2)))
        teleop = view.mode == "teleop"
        for group in self.joint_steps:
            group.visible = live and teleop
        for i, slider in enumerate(self.joints):
            slider.disabled = not (live and teleop)
            value = float(np.clip(round(float(view.q11_deg[i]), 1), slider.min, slider.max))
            # The operator's own slider is theirs while they drag it in teleop, unless a
            # move of it waits for Go or was cancelled: then it shows the target again.
            if view.resync_sliders or not (live and teleop and self._last_mode == "teleop"):
                _assign(slider, value)
        self._last_mode = view.mode
        self.readout.content = _readout_markdown(view)

        stopped = view.mode == "stopped"
        self._table_name = view.table_name
        self.table_text.content = f"Active table: **{view.table_name}**" + (
            "" if stopped else "  \nSet the mode to *stopped* to change it."
        )
        names = view.table_names or (view.table_name,)
        if tuple(self.table_pick.options) != names:
            self.table_pick.options = names
        self.table_pick.disabled = not (live and stopped and self._may_engineer)
        self.activate.disabled = not (live and stopped and self._may_engineer)
        self.train.disabled = not (live and self._may_engineer)
        self._draw_jobs(view)

    def _draw_jobs(self, view: StationView) -> None:
        # The list (and a cancel) is seen by every browser; only the holder's cancel works.
        listed = {job.id: job for job in view.jobs}
        for job_id in list(self.job_rows):
            if job_id not in listed:
                self.job_rows.pop(job_id).remove()
        for job in view.jobs:
            row = self.job_rows.get(job.id)
            if row is None:
                row = self.job_rows[job.id] = self._add_job_row(job)
            row.text.content = f"`{job.name}`: {job.text}"
            if not job.active:
                for handle in (row.bar, row.cancel):
                    if handle is not None:
                        handle.remove()
                row.bar = row.cancel = None
                continue
            if row.bar is not None:
                _assign(row.bar, round(100.0 * job.fraction, 1))
            if row.cancel is not None:
                row.cancel.disabled = not (
                    self._is_holder and job.cancellable and self._may_engineer
                )
        self.jobs_text.content = "" if view.jobs else "No training job."

    def _add_job_row(self, job: JobView) -> _JobRow:
        # Newer jobs above older ones: each row takes orders below the previous one's.
        self._job_order -= 1.0
        base = 1.0e6 + 3.0 * self._job_order
        gui = self._client.gui
        with self._training:
            text = gui.add_markdown("", order=base)
            if not job.active:
                return _JobRow(text, None, None)
            bar = gui.add_progress_bar(0.0, animated=True, order=base + 1.0)
            cancel = gui.add_button(
                cancel_job_label(job.name),
                color="red",
                disabled=True,
                order=base + 2.0,
                hint="Stop this training job (through the station's job runner)",
            )
        job_id = job.id
        cancel.on_click(self._clicked(lambda c: self._commands.cancel_job(c, job_id)))
        return _JobRow(text, bar, cancel)


def control_markdown(view: StationView, me: str) -> str:
    """Who holds control and who asks for it, as this browser (`me`) reads it."""
    if view.holder == me:
        if view.asking:
            names = ", ".join(f"`{who}`" for who in view.asking)
            return (
                f"**You hold control.** **{names} asks for control:** *Release control* "
                f"hands it to `{view.asking[0]}`; *Decline request* keeps it."
            )
        return "**You hold control.** Other browsers watch."
    if view.holder is None:
        return "Nobody holds control: take it to command the arm."
    if me in view.asking:
        return (
            f"**Watching.** You asked `{view.holder}` for control: it passes to you when "
            "that browser releases it; it frees itself if that browser disconnects or "
            "goes silent. The e-stop works from here."
        )
    return (
        f"**Watching.** Browser `{view.holder}` holds control: ask for it (it must release "
        "it to you), or take it once that browser disconnects. The e-stop works from here."
    )


def node_legend(coloring: str) -> str:
    """What the grid nodes' colours say."""
    low, high = ("0 in", "1.2 in or more") if coloring == "error" else ("0", "top 5 %")
    what = "TCP error" if coloring == "error" else "neighbour penalty"
    red = "rgb({},{},{})".format(*UNREACHED)
    return (
        f'<div style="font-size:12px">Reached nodes by {what}:'
        f'<div style="height:10px;border-radius:3px;background:{ramp_css()}"></div>'
        f'<div style="display:flex;justify-content:space-between"><span>{low}</span>'
        f"<span>{high}</span></div>"
        f'<span style="color:{red}">&#9679;</span> unreached</div>'
    )


def who_markdown(identity: Identity) -> str:
    """Who is signed in here and what that role may do (with the sign-out link)."""
    if not identity.signed_in:
        return "Not signed in: you may press E-STOP. [Sign in](/login)"
    may = {
        "viewer": "watch and press E-STOP",
        "operator": "take control, command motion and reset a stop",
        "engineer": "take control, command motion, activate tables and train",
        "admin": "do everything, users included",
    }[identity.role or "viewer"]
    return f"Signed in as **{identity.user}** ({identity.role}): you may {may}. [Sign out](/logout)"


def audit_markdown(records: list[Any]) -> str:
    """The latest audit records (newest first), one line each."""
    if not records:
        return "No record yet."
    lines = []
    for r in records:
        who = f"{r.user} ({r.role})" if r.user else "not signed in"
        outcome = "refused: " + (r.reason or "") if r.outcome == "refused" else "accepted"
        lines.append(f"`{r.at[11:19]}` {who}, {r.source}: **{r.kind}** — {outcome}")
    return "  \n".join(lines)


def _assign_content(handle: Any, content: str) -> None:
    if handle.content != content:
        handle.content = content


def _assign(handle: Any, value: Any) -> None:
    # viser skips values that did not change, so refreshing sends only what moved.
    handle.value = value


def _reset_words(is_holder: bool, may_command: bool) -> str:
    """How this tab clears a latched stop (its button is greyed out until it may)."""
    if is_holder:
        return f"press {RESET_LABEL}, then choose a mode"
    if may_command:
        return f"take control, then press {RESET_LABEL}"
    return f"an operator takes control and presses {RESET_LABEL}"


def _status_html(view: StationView, *, is_holder: bool, may_command: bool = True) -> str:
    reset = _reset_words(is_holder, may_command)
    if view.controller_lost:
        color, text = STATUS_STOPPED, f"CONTROLLER LOST: {view.controller_lost}"
    elif view.estopped:
        color, text = STATUS_STOPPED, f"E-STOP LATCHED: {reset}"
    elif view.fault:
        color, text = STATUS_STOPPED, f"FAULT: {view.fault}; once at rest, {reset}"
    elif view.stopped_by:
        color, text = STATUS_STOPPED, "STOPPED: " + "; ".join(view.stopped_by)
    elif view.mode == "stopped":
        color, text = STATUS_STOPPED, "STOPPED: choose a mode to move the arm"
    elif view.limits:
        color, text = STATUS_LIMITED, f"{view.mode.upper()}, limited: " + "; ".join(view.limits)
    else:
        color, text = STATUS_OK, view.mode.upper()
    who = "you hold control" if is_holder else "watching"
    return (
        f'<div style="background:{color};color:white;padding:8px 10px;border-radius:6px;'
        f'font-weight:600;font-size:15px" data-emma-status="{view.mode}">{text}'
        f'<div style="font-weight:400;font-size:12px">{who}</div></div>'
    )


def _readout_markdown(view: StationView) -> str:
    rows = [
        f"TCP: {format_point(view.tcp_ft)}",
        f"Target: {format_point(view.target_ft)}",
        f"TCP to target: {format_length(view.tcp_to_target_ft)}",
        f"IK error at target: {format_length(view.ik_error_ft)}",
        "Limits: " + ("; ".join(view.limits) if view.limits else "none active"),
        "Stops: " + ("; ".join(view.stopped_by) if view.stopped_by else "none"),
    ]
    if view.edge_note:
        rows.append(f"Reach: {view.edge_note}")
    if view.fault:
        rows.append(f"Fault: {view.fault}")
    if view.drive:
        rows.append(f"Drives: {view.drive}")
    return "  \n".join(rows)
