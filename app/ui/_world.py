"""The Tank contents and Sweep folders of one browser's panel.

Tank contents: every browser sees the world (its name, revision, whether the active table
was trained in it) and its objects with their sizes. An engineer who holds control edits
one object at a time while the arm is stopped at rest: pick it (or a new cylinder or box),
change its fields or drag its gizmo (the edited object shows as a translucent preview
where it would go), then Apply; or Remove it. Each edit goes through the station's one
door (`Station.put_object`, `Station.delete_object`: the role, the rest rule, the audit)
and the browser is told what it did to the active table.

Sweep: an operator who holds control plans a sweep over a rectangle of the waste (the
raster is drawn in the scene with its length, duration and coverage), starts it in
robotic mode, pauses, resumes or stops it; the folder shows the task's status and progress.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import viser

from app.scene import meshes as _meshes
from app.scene.palette import CONTENTS_PREVIEW, SWEEP_PREVIEW
from app.ui._panel import _assign
from emma.arm.tank import Box, Cylinder, Obstacle

if TYPE_CHECKING:
    from emma.control.controller import TaskState
    from emma.motion.sweep import SweepPlan
    from emma.world.file import World

NEW_CYLINDER = "(new cylinder)"
NEW_BOX = "(new box)"
APPLY_LABEL = "Apply"
REMOVE_LABEL = "Remove"
GIZMO_LABEL = "Move with gizmo"
PREVIEW_NAME = "/edit/object"
GIZMO_NAME = "/edit/gizmo"
SWEEP_PATH_NAME = "/edit/sweep"
PLAN_LABEL = "Preview sweep"
START_LABEL = "Start sweep"
PAUSE_LABEL = "Pause"
RESUME_LABEL = "Resume"
STOP_LABEL = "Stop sweep"

_DEFAULTS: dict[str, Obstacle] = {
    NEW_CYLINDER: Cylinder("new-pipe", (20.0, 10.0, 0.0), (20.0, 10.0, 20.0), 0.5),
    NEW_BOX: Box("new-box", (-20.0, 10.0, 2.0), (2.0, 2.0, 2.0)),
}


class WorldCommands(Protocol):
    def put_object(self, client_id: int, obstacle: Obstacle) -> str | None: ...
    def delete_object(self, client_id: int, name: str) -> str | None: ...
    def plan_sweep(self, client_id: int, region: tuple[float, ...], spacing: float,
                   standoff: float) -> SweepPlan | str: ...  # fmt: skip
    def start_sweep(self, client_id: int, region: tuple[float, ...], spacing: float,
                    standoff: float) -> str | None: ...  # fmt: skip
    def task(self, client_id: int, action: str) -> str | None: ...


def object_line(o: Obstacle) -> str:
    """One object's row: its name, kind and sizes (ft, deg)."""
    if isinstance(o, Cylinder):
        a, b = (", ".join(f"{v:g}" for v in p) for p in (o.start_ft, o.end_ft))
        return f"| `{o.name}` | cylinder | ({a}) to ({b}), r {o.radius_ft:g} |"
    c, s = (", ".join(f"{v:g}" for v in p) for p in (o.center_ft, o.size_ft))
    return f"| `{o.name}` | box | centre ({c}), size ({s}), yaw {o.yaw_deg:g}° |"


def world_markdown(world: World, table_fits: bool) -> str:
    """The world's name, revision and whether the active table fits, and its objects."""
    fits = (
        "the active table was trained in it"
        if table_fits
        else "**the active table was trained for another world**: robotic mode is refused "
        "until a table trained for this one is active (Training: retrain the active table)"
    )
    lines = [f"World **{world.name}** revision {world.revision} (`{world.hash[:12]}`): {fits}."]
    if world.waste is not None:
        d = world.waste.describe()
        lines.append(f"Waste surface {d['min_ft']:.1f}..{d['max_ft']:.1f} ft ({d['source']}).")
    if world.objects:
        lines += ["", "| object | kind | sizes (ft) |", "|---|---|---|"]
        lines += [object_line(o) for o in world.objects]
    else:
        lines.append("No object in the tank.")
    return "\n".join(lines)


def task_markdown(task: TaskState | None) -> str:
    """The sweep task's status and progress."""
    if task is None:
        return "No sweep has run."
    done = task.progress_ft / task.length_ft if task.length_ft > 0 else 0.0
    text = (
        f"Sweep **{task.status}**: {task.progress_ft:.1f} of {task.length_ft:.1f} ft ({done:.0%})"
    )
    return text + (f" — {task.note}" if task.note else "")


def plan_markdown(plan: SweepPlan) -> str:
    minutes = plan.duration_s / 60.0
    skipped = f", {plan.skipped_ft:.1f} ft out of reach" if plan.skipped_ft > 0 else ""
    return (
        f"{plan.lines} lines, {plan.length_ft:.1f} ft, about {minutes:.1f} min under the limits; "
        f"coverage {plan.coverage:.1%}{skipped}; gripper {plan.gripper_down_deg[0]:.0f}° "
        "from straight down (median)."
    )


class WorldPanel:
    """The Tank contents and Sweep folders of one browser (see the module docstring)."""

    def __init__(
        self,
        client: viser.ClientHandle,
        commands: WorldCommands,
        *,
        may_edit: bool,
        may_command: bool,
        order: float,
    ) -> None:
        self._client = client
        self._commands = commands
        self._may_edit = may_edit
        self._may_command = may_command
        self._world: World | None = None
        self._selected: str | None = None
        self._gizmo: viser.TransformControlsHandle | None = None
        self._preview: Any = None
        self._sweep_line: Any = None
        gui = client.gui
        with gui.add_folder("Tank contents", order=order, expand_by_default=False):
            self.text = gui.add_markdown("")
            self.pick = gui.add_dropdown("Object", (NEW_CYLINDER, NEW_BOX), visible=may_edit)
            self.name = gui.add_text("Name", initial_value="new-pipe", visible=may_edit)
            self.start = gui.add_vector3("Start (ft)", (0.0, 0.0, 0.0), step=0.1, visible=False)
            self.end = gui.add_vector3("End (ft)", (0.0, 0.0, 1.0), step=0.1, visible=False)
            self.radius = gui.add_number("Radius (ft)", 0.5, min=0.01, step=0.05, visible=False)
            self.center = gui.add_vector3("Centre (ft)", (0.0, 0.0, 0.0), step=0.1, visible=False)
            self.size = gui.add_vector3("Size (ft)", (1.0, 1.0, 1.0), step=0.1, visible=False)
            self.yaw = gui.add_number("Yaw (deg)", 0.0, step=1.0, visible=False)
            self.move = gui.add_checkbox(GIZMO_LABEL, initial_value=False, visible=may_edit)
            self.apply = gui.add_button(APPLY_LABEL, disabled=True, visible=may_edit)
            self.remove = gui.add_button(REMOVE_LABEL, color="red", disabled=True, visible=False)
        with gui.add_folder("Sweep", order=order + 0.1, expand_by_default=False):
            self.region_x = gui.add_vector2("x range (ft)", (22.0, 30.0), step=0.5)
            self.region_y = gui.add_vector2("y range (ft)", (-6.0, 6.0), step=0.5)
            self.spacing = gui.add_number("Line spacing (ft)", 1.0, min=0.1, max=10.0, step=0.1)
            self.standoff = gui.add_number("Standoff (ft)", 2.5, min=0.25, max=10.0, step=0.25)
            self.plan_button = gui.add_button(PLAN_LABEL)
            self.plan_text = gui.add_markdown("")
            self.start_sweep = gui.add_button(START_LABEL, color="green", disabled=True)
            self.task_buttons = gui.add_button_group(
                "Task", (PAUSE_LABEL, RESUME_LABEL, STOP_LABEL)
            )
            self.task_text = gui.add_markdown(task_markdown(None))
        self.pick.on_update(self._on_pick)
        self.move.on_update(lambda _: self._show_gizmo())
        for handle in (self.start, self.end, self.radius, self.center, self.size, self.yaw):
            handle.on_update(lambda _: self._draw_preview())
        self.apply.on_click(self._clicked(self._apply))
        self.remove.on_click(
            self._clicked(lambda c: self._commands.delete_object(c, self._selected or ""))
        )
        self.plan_button.on_click(self._clicked(self._plan))
        self.start_sweep.on_click(self._clicked(self._start))
        self.task_buttons.on_click(self._task_clicked)

    # ------------------------------------------------------------------ refresh

    def refresh(
        self, world: World, *, table_fits: bool, stopped: bool, holder: bool, task: TaskState | None
    ) -> None:
        """Redraw for the world, the table's fit, the mode, control and the task."""
        if world is not self._world:
            self._world = world
            self.text.content = world_markdown(world, table_fits)
            names = (*(o.name for o in world.objects), NEW_CYLINDER, NEW_BOX)
            if tuple(self.pick.options) != names:
                self.pick.options = names
            keep = self._selected in names
            self._select(self._selected if keep and self._selected else str(self.pick.value))
        edit = self._may_edit and holder and stopped
        self.apply.disabled = not edit
        self.remove.disabled = not edit
        running = task is not None and task.active
        self.start_sweep.disabled = not (
            self._may_command and holder and table_fits and not running
        )
        self.plan_button.disabled = not table_fits
        self.task_text.content = task_markdown(task)

    def _on_pick(self, event: viser.GuiEvent) -> None:
        if event.client is not None:
            self._select(str(self.pick.value))

    def _select(self, choice: str) -> None:
        """Show the fields of the picked object (or of a new one)."""
        world = self._world
        existing = {o.name: o for o in world.objects} if world is not None else {}
        obstacle = existing.get(choice) or _DEFAULTS.get(choice) or _DEFAULTS[NEW_CYLINDER]
        self._selected = choice if choice in existing else None
        if self.pick.value != choice and choice in self.pick.options:
            _assign(self.pick, choice)
        _assign(self.name, obstacle.name)
        self.name.disabled = choice in existing  # a rename is a removal and an addition
        cylinder = isinstance(obstacle, Cylinder)
        for handle in (self.start, self.end, self.radius):
            handle.visible = self._may_edit and cylinder
        for handle in (self.center, self.size, self.yaw):
            handle.visible = self._may_edit and not cylinder
        self.remove.visible = self._may_edit and choice in existing
        if isinstance(obstacle, Cylinder):
            _assign(self.start, obstacle.start_ft)
            _assign(self.end, obstacle.end_ft)
            _assign(self.radius, obstacle.radius_ft)
        else:
            _assign(self.center, obstacle.center_ft)
            _assign(self.size, obstacle.size_ft)
            _assign(self.yaw, obstacle.yaw_deg)
        self._show_gizmo()
        self._draw_preview()

    # ------------------------------------------------------------------ editing

    def edited(self) -> Obstacle:
        """The object the fields describe (`ConfigurationError` when they cannot be one)."""
        name = str(self.name.value).strip()
        if self.start.visible:
            return Cylinder(
                name, _point(self.start.value), _point(self.end.value), float(self.radius.value)
            )
        return Box(name, _point(self.center.value), _point(self.size.value), float(self.yaw.value))

    def _apply(self, client_id: int) -> str | None:
        try:
            obstacle = self.edited()
        except ValueError as error:
            return str(error)
        return self._commands.put_object(client_id, obstacle)

    def _show_gizmo(self) -> None:
        """The translation gizmo at the edited object's centre, while asked for."""
        scene = self._client.scene
        if not (self._may_edit and self.move.value):
            if self._gizmo is not None:
                self._gizmo.remove()
                self._gizmo = None
            return
        try:
            center = np.asarray(self.edited().center_ft, dtype=float)
        except ValueError:
            return
        if self._gizmo is None:
            self._gizmo = scene.add_transform_controls(
                GIZMO_NAME, scale=4.0, disable_rotations=True, depth_test=False, position=center
            )
            self._gizmo.on_update(self._on_drag)
        else:
            self._gizmo.position = tuple(center)

    def _on_drag(self, event: viser.TransformControlsEvent) -> None:
        """Dragging the gizmo moves the edited object's fields (Apply commits)."""
        if event.client is None:
            return
        try:
            obstacle = self.edited()
        except ValueError:
            return
        offset = np.asarray(event.target.position, dtype=float) - np.asarray(obstacle.center_ft)
        moved = obstacle.moved(tuple(float(v) for v in offset))  # type: ignore[arg-type]
        if isinstance(moved, Cylinder):
            _assign(self.start, _point(moved.start_ft))
            _assign(self.end, _point(moved.end_ft))
        else:
            _assign(self.center, _point(moved.center_ft))
        self._draw_preview()

    def _draw_preview(self) -> None:
        """The edited object, translucent, where Apply would put it."""
        if not self._may_edit:
            return
        try:
            mesh = _meshes.object_mesh(self.edited())
        except ValueError:
            return
        self._preview = self._client.scene.add_mesh_simple(
            PREVIEW_NAME,
            np.asarray(mesh.vertices, dtype=np.float32),
            np.asarray(mesh.faces, dtype=np.uint32),
            color=CONTENTS_PREVIEW,
            opacity=0.45,
        )

    # ------------------------------------------------------------------ the sweep

    def _sweep_args(self) -> tuple[tuple[float, ...], float, float]:
        x0, x1 = (float(v) for v in self.region_x.value)
        y0, y1 = (float(v) for v in self.region_y.value)
        return (x0, x1, y0, y1), float(self.spacing.value), float(self.standoff.value)

    def _plan(self, client_id: int) -> str | None:
        plan = self._commands.plan_sweep(client_id, *self._sweep_args())
        if isinstance(plan, str):
            self.plan_text.content = ""
            return plan
        self.plan_text.content = plan_markdown(plan)
        points = np.asarray(plan.points_ft, dtype=np.float32)
        self._sweep_line = self._client.scene.add_line_segments(
            SWEEP_PATH_NAME,
            np.stack([points[:-1], points[1:]], axis=1),
            colors=SWEEP_PREVIEW,
            thickness=4.0,
            thickness_units="screen",
        )
        return None

    def _start(self, client_id: int) -> str | None:
        return self._commands.start_sweep(client_id, *self._sweep_args())

    def _task_clicked(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        action = {PAUSE_LABEL: "pause", RESUME_LABEL: "resume", STOP_LABEL: "cancel"}
        message = self._commands.task(event.client.client_id, action[str(event.target.value)])
        _notify(self._client, message)

    def _clicked(self, action: Callable[[int], str | None]) -> Callable[[viser.GuiEvent], None]:
        def callback(event: viser.GuiEvent) -> None:
            if event.client is not None:
                _notify(self._client, action(event.client.client_id))

        return callback


def _point(values: Any) -> tuple[float, float, float]:
    """Three numbers (ft), to the thousandth."""
    x, y, z = (round(float(v), 3) for v in values)
    return (x, y, z)


def _notify(client: viser.ClientHandle, message: str | None) -> None:
    if message:
        client.add_notification("Not done", message, color="red", auto_close_seconds=6.0)


__all__ = [
    "WorldCommands",
    "WorldPanel",
    "object_line",
    "plan_markdown",
    "task_markdown",
    "world_markdown",
]
