"""The viser server of the station: scene, one panel per browser, the operator rule, and
the loop that carries controller state to the browsers.

Threads: the controller's tick only drops its state in a mailbox (`_on_state`, a few
microseconds); the UI thread (`_run`) turns the latest state into one atomic scene update
at most `max_rate_hz` times a second and refreshes the panels at `panel_rate_hz`.
viser runs the browsers' callbacks in its thread pool; they call the station's objects.

What a browser's panel asks is in `app.ui._commands` (each command checked against the
sender's rights by `StationUi.attempt`); how a controller state reads on the page is in
`app.ui._adapters`.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from app.access.roles import ANONYMOUS, Action, Identity, allowed
from app.errors import ControlNotHeldError
from app.ui import _view, _viser_fixes
from app.ui._admission import RIGHTS_CLOSE_CODE, Admission, close_client
from app.ui._camera import camera_pose, side_on_stale
from app.ui._control import ControlRequests
from app.ui._gripper import GripperFeed
from app.ui._lag import LagMeter
from app.ui._liveness import PageWatch
from app.ui._panel import OperatorPanel, audit_markdown
from app.ui._pending import Pending, joint_pending, target_pending
from app.ui._recordings import RecordingsPanel
from app.ui._scene import StationScene
from app.ui._view import StationView
from app.ui._world import WorldPanel
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT, INDEPENDENT_JOINT_NAMES

if TYPE_CHECKING:
    from app.station import ActiveTable, Station
    from app.worlds import WorldChange
    from emma.control.controller import ControllerState

from app.ui._adapters import _scene_inputs, _target_key, controller_lost, log_once, view_from_state
from app.ui._commands import _Commands, _WorldCommands, operator_id

TARGET_NAME = "/target"
GIZMO_PX = 110.0
"""Size of the target gizmo on screen (pixels): the same at every zoom."""
AUDIT_PERIOD_S = 2.0
"""How often the panels of engineers and admins redraw the latest audit records."""
AUDIT_LINES = 8
SIDE_ON_TURN_RAD = math.radians(1.0)
"""A side-on camera turns with the mast once the mast has turned this far."""
PREVIEW_PERIOD_S = 0.15
"""During a drag that waits for Go, the preview is recomputed at most this often."""
RESYNC_S = 0.6
"""After a joint move is held for Go or cancelled, the sliders show the targets this long."""
GIZMO_SNAP_FT = 0.01
"""A gizmo within this of the TCP is left where it is (no message for a hair's move)."""
LIMITED_HOLD_S = 0.5
"""The arm stays painted "limited" this long after the last limited tick (no flicker)."""
RIGHTS_PERIOD_S = 0.5
"""How often each browser's sign-in is checked again (a removed user, a lowered role, a
signed-out or expired session): its tab is told and dropped within a second."""
SNAP_TRIES = 3
"""A refused gizmo target is moved to the nearest reachable point the refusal names: tries
at most (each refusal of that point names its own nearest)."""
EDGE_NOTE = (
    "{distance_ft:.2f} ft beyond the table's trained cells (extrapolated: "
    "expect more joint motion per inch)"
)
"""The panel's note for a target the IK answers beyond the table's reached cells."""


@dataclass
class _Session:
    """One connected browser: its panel and its own target gizmo."""

    client: viser.ClientHandle
    panel: OperatorPanel
    gizmo: viser.TransformControlsHandle
    world: WorldPanel | None = None
    recordings: RecordingsPanel | None = None
    """The Recordings folder: an engineer's or an admin's only."""
    identity: Identity = ANONYMOUS
    dragging: bool = False
    gizmo_live: bool | None = None
    view: str | None = None
    view_mast: float | None = None
    camera_on: bool = False
    camera_failures: int = 0
    camera_next: float = 0.0
    """When the gripper camera may next ask this page for a picture (monotonic s)."""
    dropped: bool = False
    """Its rights changed: it is being disconnected (commands are refused meanwhile)."""

    @property
    def me(self) -> str:
        return operator_id(self.client.client_id)


@dataclass
class UiStats:
    """Cost of the UI, for the benchmark: seconds per scene update and per state hand-off."""

    update_s: list[float] = field(default_factory=list)
    handoff_s: list[float] = field(default_factory=list)
    camera_frames: int = 0
    camera_bytes: int = 0
    camera_failures: int = 0
    probe_rtt_s: list[float] = field(default_factory=list)
    updates: int = 0

    def clear(self) -> None:
        self.update_s.clear()
        self.handoff_s.clear()
        self.probe_rtt_s.clear()
        self.updates = 0


class StationUi:
    """The running UI. Build it with `start_ui`; `port` is the port viser bound."""

    def __init__(
        self,
        station: Station,
        *,
        host: str,
        port: int,
        max_rate_hz: float,
        panel_rate_hz: float,
        measure: bool,
    ) -> None:
        self._station = station
        self._controller = station.controller
        self._model = station.model
        self._min_period_s = 1.0 / max_rate_hz
        self._panel_period_s = 1.0 / panel_rate_hz
        self.stats = UiStats() if measure else None
        self._lock = threading.RLock()
        self._sessions: dict[int, _Session] = {}
        self.requests = ControlRequests(self._controller)
        self.watch = PageWatch(self)
        """The holder's page, probed while the arm may move (`app.ui._liveness`)."""
        self.lag = LagMeter()
        """How late the station itself runs (never counted against a browser)."""
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._dirty_table = True
        self._dirty_world = False
        self._dirty_jobs = True
        self._panels_due = True
        self._jobs: tuple[_view.JobView, ...] = ()
        self._ghost_key: tuple[float, ...] | None = None
        self._ghost_q: np.ndarray | None = None
        # The ghost's target and, when the IK extrapolates there, its distance beyond the
        # table's reached cells (ft): one tuple, read by the panels' threads.
        self._ghost_beyond: tuple[tuple[float, ...], float | None] | None = None
        self._snap: tuple[np.ndarray, str] | None = None
        self._limited_until = 0.0
        self._pending: Pending | None = None
        self._resync_until = 0.0
        self._last_preview = 0.0

        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        # Before anything connects: only the gateway's ticketed connections get in.
        self.admission = Admission()
        self.admission.install(self.server)
        self.server.gui.configure_theme(
            show_share_button=False, control_width="medium", brand_color=(40, 90, 160)
        )
        self.scene = StationScene(self.server, self._model)
        camera = self.server.initial_camera
        # The whole tank in frame (the Overview preset), whatever the arm does.
        overview = camera_pose(
            "Overview", q=np.asarray(station.controller.state.q_measured), model=self._model
        )
        camera.position = tuple(overview.position)
        camera.look_at = tuple(overview.look_at)
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self._unsubscribe: list[Callable[[], None]] = [
            self._controller.subscribe(self._on_state),
            station.subscribe_table(self._on_table),
            station.subscribe_world(self._on_world),
            station.jobs.subscribe(self._on_job),
        ]
        self._latest: ControllerState = self._controller.state
        self._thread = threading.Thread(target=self._run, name="emma-ui", daemon=True)
        self._thread.start()
        self.watch.start()
        self.gripper = GripperFeed(self)
        """The gripper camera's pictures (`app.ui._gripper`)."""
        self.gripper.start()
        self._rights = threading.Thread(
            target=self._rights_loop, name="emma-ui-rights", daemon=True
        )
        self._rights.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    def stop(self) -> None:
        """Stop the UI thread and the viser server; releases a browser's control."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._wake.set()
        for unsubscribe in self._unsubscribe:
            unsubscribe()
        self._thread.join(timeout=5.0)
        self.watch.join(timeout_s=5.0)
        self.gripper.join(timeout_s=5.0)
        self._rights.join(timeout=5.0)
        self.watch.probe_page(None)
        self.lag.stop()
        with self._lock:
            for client_id in list(self._sessions):
                self._release(client_id)
        self.server.stop()

    # ------------------------------------------------------------------ inputs

    def _on_state(self, state: ControllerState) -> None:
        # Runs in the controller's tick: hand off and return.
        start = time.perf_counter()
        self._latest = state
        self._wake.set()
        if self.stats is not None:
            self.stats.handoff_s.append(time.perf_counter() - start)

    def _on_table(self, active: ActiveTable) -> None:
        self._dirty_table = True
        self._ghost_key = None
        self._ghost_beyond = None  # another table has other trained cells
        self._wake.set()

    def _on_world(self, change: WorldChange) -> None:
        self._dirty_world = True
        self._ghost_key = None
        self._ghost_beyond = None
        self._panels_due = True
        self._wake.set()

    def _on_job(self, record: Any) -> None:
        self._dirty_jobs = True
        self._wake.set()

    def _on_connect(self, client: viser.ClientHandle) -> None:
        viser_loop = self.server._websock_server._background_event_loop
        if viser_loop is not None:  # the loop that carries the probe's round trips
            self.lag.watch(viser_loop)
        me = operator_id(client.client_id)
        identity = self.admission.identity(client.client_id) or ANONYMOUS
        identity = replace(identity, client=me)
        panel = OperatorPanel(client, self._model, _Commands(self), me=me, identity=identity)
        start = np.asarray(self._target_or_tcp(self._latest), dtype=float)
        gizmo = client.scene.add_transform_controls(
            TARGET_NAME,
            scale=GIZMO_PX,
            fixed=True,
            disable_rotations=True,
            depth_test=False,
            line_width=3.0,
            position=start,
        )
        world = WorldPanel(
            client,
            _WorldCommands(self),
            may_edit=allowed(identity, "world"),
            may_command=allowed(identity, "motion"),
            order=4.5,
        )
        recordings = (
            RecordingsPanel(client, self._recordings, order=6.5)
            if allowed(identity, "recordings")
            else None
        )
        session = _Session(
            client=client,
            panel=panel,
            gizmo=gizmo,
            identity=identity,
            world=world,
            recordings=recordings,
        )
        gizmo.on_update(lambda event: self._on_gizmo(session, event))
        # Drawn once before the UI thread knows the session (one thread per panel).
        self._refresh_panel(session, self._build_view(self._latest))
        with self._lock:
            self._sessions[client.client_id] = session
        door = self._station.door
        if door is not None:  # its presses take the door's lane (`app.door._ui`)
            door.estop_button(panel.estop_uuid, present=True)
        if recordings is not None:  # last: the panel is up meanwhile
            recordings.refresh()

    def _recordings(self) -> list[Any]:
        """The recordings' summaries, oldest first, read in a worker process (a file
        without a summary is read through: seconds for a big one)."""
        from app.pool import tasks

        station = self._station
        return station.work("plot", tasks.recording_summaries, station.settings.recordings_dir)

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        me = operator_id(client.client_id)
        self.admission.forget(client.client_id)
        with self._lock:
            session = self._sessions.pop(client.client_id, None)
            self.requests.forget(me)
            # The holder's page is gone: a controlled stop now, and control frees itself
            # (requests addressed to this holder lapse with it).
            if self._holder() == me:
                self._controller.operator_disconnected(me)
        if self.watch.probed == me:
            self.watch.probe_page(None)
        door = self._station.door
        if door is not None and session is not None:
            door.estop_button(session.panel.estop_uuid, present=False)

    def _on_gizmo(self, session: _Session, event: viser.TransformControlsEvent) -> None:
        if event.client is None:
            return
        session.dragging = event.phase != "end"
        client_id = event.client.client_id
        if self._holder() != operator_id(client_id):
            return
        point = np.asarray(event.target.position, dtype=float)
        tcp = np.asarray(self._latest.tcp_commanded_ft, dtype=float)
        far = float(np.linalg.norm(point - tcp)) > self._station.settings.confirm_distance_ft
        if far or session.panel.previews_every_drag:
            # Seen, not sent: the ghost and the path show what Go would do.
            now = time.monotonic()
            if event.phase == "end" or now - self._last_preview >= PREVIEW_PERIOD_S:
                self._last_preview = now
                message = self._preview_target(point, operator_id(client_id))
                if message and event.phase == "end":
                    session.panel.say(message)
            return
        self._pending = None
        message = self._commands_call(
            client_id,
            "target",
            "motion",
            {"x_ft": point[0], "y_ft": point[1], "z_ft": point[2]},
            lambda me: self._send_target(point, me),
        )
        if message and event.phase == "end":
            session.panel.say(message)

    def _send_target(self, point_ft: np.ndarray, me: str) -> None:
        """Send a gizmo target; outside the workspace, send the nearest reachable point and
        say so (the ghost is drawn snapped there)."""
        from emma.control.controller import OutOfWorkspaceError

        try:
            self._controller.set_target(point_ft, client_id=me)
            self._snap = None
            return
        except OutOfWorkspaceError as error:
            nearest = np.asarray(error.nearest_ft, dtype=float)
        # The nearest point is one the IK answers (but rarely: then its own nearest, a few
        # thousandths of a foot on).
        for _ in range(SNAP_TRIES):
            try:
                self._controller.set_target(nearest, client_id=me)
            except OutOfWorkspaceError as error:
                nearest = np.asarray(error.nearest_ft, dtype=float)
                continue
            self._snap = (
                nearest,
                f"target moved into the workspace: {_view.format_point(nearest)}",
            )
            return
        self._snap = (nearest, "target outside the workspace: no reachable point taken near it")

    # ------------------------------------------------------------------ waiting for Go

    def _preview_target(self, point_ft: np.ndarray, me: str) -> str | None:
        """Make robotic target `point_ft` wait for Go (with its figures); None when done,
        else why not."""
        try:
            preview = self._station.preview_target(point_ft)
        except Exception as error:
            return str(error) or type(error).__name__
        ghost = self._station.active_table.ik.solve(preview.end_ft[None])
        self._pending = target_pending(preview, owner=me, ghost_q=np.asarray(ghost.q[0]))
        self._panels_due = True
        self._wake.set()
        return None

    def _joint_move(self, client_id: int, joints_rad: dict[str, float]) -> str | None:
        """A teleop joint move: at once when small, else it waits for Go."""
        me = operator_id(client_id)
        state = self._latest
        current = np.asarray(state.joint_targets, dtype=float)
        largest = max(
            abs(value - current[INDEPENDENT_JOINT_NAMES.index(name)])
            for name, value in joints_rad.items()
        )
        if (
            self._holder() == me
            and math.degrees(largest) > self._station.settings.confirm_angle_deg
        ):
            model = self._model
            self._pending = joint_pending(
                owner=me,
                q11=current,
                joints_rad=joints_rad,
                v_max=np.asarray(model.velocity_limits)[list(FIRST_JOINT_OF_INDEPENDENT)],
                a_max=np.asarray(model.acceleration_limits)[list(FIRST_JOINT_OF_INDEPENDENT)],
            )
            self._resync_sliders()
            return None
        self._pending = None
        return self._commands_call(
            client_id,
            "joints",
            "motion",
            {"angles_deg": {n: math.degrees(v) for n, v in joints_rad.items()}},
            lambda me: self._controller.set_joint_targets(joints_rad, client_id=me),
        )

    def _resync_sliders(self) -> None:
        """Show the controller's joint targets on every slider, the holder's too, now."""
        self._resync_until = time.monotonic() + RESYNC_S
        self._panels_due = True
        self._wake.set()

    def _go(self, client_id: int) -> str | None:
        me = operator_id(client_id)
        pending = self._pending
        if pending is None or pending.owner != me:
            return "Nothing waits for Go from this browser."
        self._pending = None
        self._panels_due = True
        if pending.kind == "target":
            assert pending.target_ft is not None
            target = pending.target_ft
            return self._commands_call(
                client_id,
                "target",
                "motion",
                {"x_ft": target[0], "y_ft": target[1], "z_ft": target[2], "confirmed": True},
                lambda me: self._send_target(target, me),
            )
        joints = pending.joints_rad or {}
        return self._commands_call(
            client_id,
            "joints",
            "motion",
            {"angles_deg": {n: math.degrees(v) for n, v in joints.items()}, "confirmed": True},
            lambda me: self._controller.set_joint_targets(joints, client_id=me),
        )

    def _cancel(self, client_id: int) -> str | None:
        pending = self._pending
        if pending is not None and pending.owner == operator_id(client_id):
            self._pending = None
            self._resync_sliders()
        return None

    def _drop_stale_pending(self, state: ControllerState) -> None:
        """A pending command lapses when its browser no longer holds control, or the mode
        it was made in ended (an e-stop, a stop, another mode)."""
        pending = self._pending
        if pending is None:
            return
        mode = "robotic" if pending.kind == "target" else "teleop"
        if self._holder() != pending.owner or state.mode != mode or state.estopped:
            self._pending = None
            self._panels_due = True

    # ------------------------------------------------------------------ the loop

    def _run(self) -> None:
        last_update = 0.0
        last_panel = 0.0
        last_audit = 0.0
        while not self._stopping.is_set():
            self._wake.wait(timeout=0.5)
            if self._stopping.is_set():
                break
            wait = last_update + self._min_period_s - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            self._wake.clear()
            state = self._latest
            try:
                last_update = time.monotonic()
                self._update_scene(state)
                if self._panels_due or time.monotonic() - last_panel >= self._panel_period_s:
                    self._panels_due = False
                    last_panel = time.monotonic()
                    self._refresh_panels(state)
                self._follow_views()
                if time.monotonic() - last_audit >= AUDIT_PERIOD_S:
                    last_audit = time.monotonic()
                    self._refresh_audit()
            except Exception as error:  # the UI must outlive one bad update
                import traceback

                where = "".join(traceback.format_exception(error)[-4:])
                print(f"emma ui: update failed: {type(error).__name__}: {error}\n{where}",
                      file=sys.stderr)  # fmt: skip

    def _update_scene(self, state: ControllerState) -> None:
        start = time.perf_counter()
        if self._dirty_table:
            self._dirty_table = False
            self._draw_table()
        if self._dirty_world:
            self._dirty_world = False
            self._model = self._station.model
            self.scene.set_contents(self._model.tank)
        view = _scene_inputs(state)
        status = view.status
        now = time.monotonic()
        if status == "limited":
            self._limited_until = now + LIMITED_HOLD_S
        elif status == "ok" and now < self._limited_until:
            status = "limited"
        self._drop_stale_pending(state)
        pending = self._pending
        ghost_q: np.ndarray | None
        if pending is not None:
            ghost_q, snapped, path = pending.ghost_q, False, pending.path_ft
        else:
            ghost_q, snapped = self._ghost_for(view.target_ft)
            path = view.path_ft
        with self.server.atomic():
            sent = self.scene.set_arm(view.q_rad, status)
            self.scene.set_commanded(view.q_commanded_ghost)
            self.scene.set_ghost(ghost_q, snapped=snapped, preview=pending is not None)
            self.scene.set_path(path)
            self._move_gizmos(
                view.tcp_ft if pending is None or pending.target_ft is None else pending.target_ft
            )
        if self.stats is not None and sent:
            self.stats.update_s.append(time.perf_counter() - start)
            self.stats.updates += 1

    def _draw_table(self) -> None:
        table = self._station.active_table.table
        grid = table.grid
        self.scene.set_table_nodes(
            grid.nodes,
            inside=grid.inside,
            reached=table.reached,
            error_ft=table.error_ft,
            penalty=table.penalty,
            plane=grid.kind == "plane",
        )

    def _ghost_for(self, target_ft: np.ndarray | None) -> tuple[np.ndarray | None, bool]:
        """The arm at the target's IK solution (solved once per distinct target), and
        whether the target was snapped from outside the workspace."""
        if target_ft is None:
            self._ghost_key = None
            self._ghost_q = None
            return None, False
        key = _target_key(target_ft)
        if key != self._ghost_key:
            self._ghost_key = key
            result = self._station.active_table.ik.solve(np.asarray(target_ft, dtype=float)[None])
            self._ghost_q = np.asarray(result.q[0], dtype=float)
            beyond = float(result.hull_distance_ft[0]) if bool(result.extrapolated[0]) else None
            self._ghost_beyond = (key, beyond)
        return self._ghost_q, self._snap_note(target_ft) is not None

    def _snap_note(self, target_ft: np.ndarray | None) -> str | None:
        snap = self._snap
        if snap is None or target_ft is None or not np.allclose(snap[0], target_ft, atol=1e-6):
            return None
        return snap[1]

    def _edge_note(self, target_ft: np.ndarray | None) -> str | None:
        """The panel's note for a target beyond the table's reached cells, where the IK
        extrapolates and a TCP step can take more joint motion than inside (known once the
        UI thread has solved the target's ghost); None otherwise."""
        beyond = self._ghost_beyond
        if target_ft is None or beyond is None:
            return None
        key, distance_ft = beyond
        if distance_ft is None or key != _target_key(target_ft):
            return None
        return EDGE_NOTE.format(distance_ft=distance_ft)

    def _move_gizmos(self, target_ft: np.ndarray | None) -> None:
        """Every gizmo not being dragged sits at `target_ft`: the TCP, so that a drag
        starts from where the arm is (or the target that waits for Go)."""
        if target_ft is None:
            return
        holder = self._holder()
        with self._lock:
            sessions = list(self._sessions.values())
        for session in sessions:
            live = holder == operator_id(session.client.client_id)
            if session.gizmo_live != live:
                session.gizmo_live = live
                # A watcher's gizmo shows the target but cannot be dragged.
                session.gizmo.disable_axes = not live
                session.gizmo.disable_sliders = not live
                session.gizmo.opacity = 1.0 if live else 0.35
            if not session.dragging and not np.allclose(
                session.gizmo.position, target_ft, atol=GIZMO_SNAP_FT
            ):
                session.gizmo.position = np.asarray(target_ft, dtype=float)

    def _refresh_panels(self, state: ControllerState) -> None:
        view = self._build_view(state)
        with self._lock:
            sessions = list(self._sessions.values())
        for session in sessions:
            self._refresh_panel(session, view)

    # ------------------------------------------------------------------ views

    def set_view(self, client_id: int, view: str) -> str | None:
        """Point browser `client_id`'s camera by preset `view` (Side-on then follows the
        mast)."""
        with self._lock:
            session = self._sessions.get(client_id)
        if session is None:
            return None
        try:
            self._aim(session, view)
        except ValueError as error:
            return str(error)
        return None

    def _aim(self, session: _Session, view: str) -> None:
        q = np.asarray(self._latest.q_measured, dtype=float)
        pose = camera_pose(view, q=q, model=self._model)
        camera = session.client.camera
        with session.client.atomic():
            camera.up_direction = tuple(pose.up)
            camera.position = tuple(pose.position)
            camera.look_at = tuple(pose.look_at)
        session.view = view
        session.view_mast = float(q[0])

    def _follow_views(self) -> None:
        """Side-on cameras turn with the mast."""
        mast = float(self._latest.q_measured[0])
        with self._lock:
            sessions = [s for s in self._sessions.values() if s.view == "Side-on"]
        for session in sessions:
            if side_on_stale(mast, session.view_mast, tolerance_rad=SIDE_ON_TURN_RAD):
                self._aim(session, "Side-on")

    def set_gripper_camera(self, client_id: int, on: bool) -> str | None:
        with self._lock:
            session = self._sessions.get(client_id)
            if session is not None:
                session.camera_on = on
        self.gripper.wake()
        return None

    def _refresh_audit(self) -> None:
        with self._lock:
            readers = [s for s in self._sessions.values() if s.panel.audit_text is not None]
        if readers:
            text = audit_markdown(self._station.audit.query(limit=AUDIT_LINES))
            for session in readers:
                session.panel.show_audit(text)

    def _refresh_panel(self, session: _Session, view: StationView) -> None:
        session.panel.refresh(view)
        if session.world is not None:
            session.world.refresh(
                self._station.world,
                table_fits=self._station.table_fits,
                stopped=view.mode == "stopped",
                holder=view.holder == session.me,
                task=self._latest.task,
            )

    def _build_view(self, state: ControllerState) -> StationView:
        if self._dirty_jobs:
            self._dirty_jobs = False
            records = self._station.jobs.records(limit=20)
            self._jobs = _view.panel_jobs(
                [
                    _view.job_view(
                        r.id,
                        r.name,
                        r.status,
                        r.progress,
                        cancel_requested=r.cancel_requested,
                        error=r.error,
                    )
                    for r in records
                ]
            )
        names = tuple(entry.name for entry in self._station.tables.entries())
        return view_from_state(
            state,
            holder=self._holder(),
            table_name=self._station.active_table.name,
            table_names=names,
            jobs=self._jobs,
            workspace_note=self._snap_note(state.target_ft),
            edge_note=self._edge_note(state.target_ft),
            asking=self.requests.asking(),
            controller_lost=controller_lost(self._station.controller_health()),
            pending=self._pending,
            resync_sliders=time.monotonic() < self._resync_until,
        )

    # ------------------------------------------------------------------ rights

    def _rights_loop(self) -> None:
        while not self._stopping.wait(RIGHTS_PERIOD_S):
            with self._lock:
                sessions = list(self._sessions.values())
            for session in sessions:
                try:
                    self._recheck(session)
                except Exception as error:  # one bad check never ends the others
                    log_once(f"emma ui: rights check failed: {type(error).__name__}: {error}")

    def _recheck(self, session: _Session) -> None:
        """A browser whose sign-in changed since it connected is told, loses control, and
        is dropped: the page reconnects as what it is now (or goes to the login page)."""
        _, changed = self._station.gate.recheck(session.identity)
        if changed is None or session.dropped:
            return
        me = session.me
        self._station.audit.record(
            "rights", session.identity, "ui", {"browser": me}, outcome="refused", reason=changed
        )
        if self._holder() == me:
            self._controller.operator_disconnected(me)
        self.requests.forget(me)
        session.panel.tell("Signed in no longer as before", f"{changed}: this page reloads.")
        close_client(self.server, session.client.client_id, RIGHTS_CLOSE_CODE, changed)
        session.dropped = True

    # ------------------------------------------------------------------ operator rule

    def _holder(self) -> str | None:
        return self._controller.operator

    def page_operator(self, page: str, identity: Identity) -> str | None:
        """The operator id (`operator_id`) of the page whose token is `page`, when that
        page is connected and signed in as `identity`; else None (its jog pad's websocket
        is refused)."""
        client_id = self.admission.page_client(page, identity)
        return None if client_id is None else operator_id(client_id)

    def _release(self, client_id: int) -> None:
        self._controller.release_operator(operator_id(client_id))

    def _session_of(self, me: str) -> _Session | None:
        with self._lock:
            return next((s for s in self._sessions.values() if s.me == me), None)

    def _changed_hands(self) -> None:
        # Redraw every panel at once (not at the next refresh): who may command has changed.
        self._panels_due = True
        self._wake.set()

    def identity_of(self, client_id: int) -> Identity:
        """Who browser `client_id` is signed in as (anonymous if unknown)."""
        with self._lock:
            session = self._sessions.get(client_id)
        if session is not None:
            return session.identity
        found = self.admission.identity(client_id)
        return ANONYMOUS if found is None else replace(found, client=operator_id(client_id))

    def _commands_call(
        self,
        client_id: int,
        kind: str,
        action: Action,
        params: dict[str, Any],
        run: Callable[[str], object],
    ) -> str | None:
        """Run `run(operator id)` for browser `client_id` through the station's one door
        (its role allows `action`, it holds control; recorded either way); else the
        sentence that says why not."""
        me = operator_id(client_id)

        def held() -> object:
            holder = self._holder()
            if holder != me:
                raise ControlNotHeldError(
                    "Take control first (nobody holds it)."
                    if holder is None
                    else f"Browser {holder} holds control; it must release it first."
                )
            return run(me)

        return self.attempt(client_id, kind, action, params, held)

    def attempt(
        self,
        client_id: int,
        kind: str,
        action: Action,
        params: dict[str, Any],
        run: Callable[[], object],
    ) -> str | None:
        """`Station.command` for a browser: None when done, else why not (in words)."""
        try:
            self._station.command(self.identity_of(client_id), "ui", kind, action, params, run)
        except Exception as error:  # the station's errors say what was wrong and what is allowed
            return str(error) or type(error).__name__
        return None

    def _target_or_tcp(self, state: ControllerState) -> np.ndarray:
        inputs = _scene_inputs(state)
        return inputs.target_ft if inputs.target_ft is not None else inputs.tcp_ft


START_TIMEOUT_S = 600.0
"""How long `start_ui` waits for the station to be ready."""


def start_ui(
    station: Station,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    max_rate_hz: float = 50.0,
    panel_rate_hz: float = 10.0,
    measure: bool = False,
) -> StationUi:
    """Start the viser UI on `station` (its controller, tables and jobs); returns a handle.

    host, port: where viser listens (a taken port makes viser take the next one: read
    `handle.port`). max_rate_hz: most scene updates a second (default 50, the controller
    rate). panel_rate_hz: how often the panels' read-outs refresh. measure: keep timings
    in `handle.stats` (for `bench/ui.py`). Waits until the station is ready (its
    controller ticks and the kernels are compiled), at most `START_TIMEOUT_S`.
    """
    if not station.wait_ready(START_TIMEOUT_S):
        health = station.controller_health()
        raise RuntimeError(
            f"the station is not ready after {START_TIMEOUT_S:g} s (controller "
            f"{health.status}{': ' + health.error if health.error else ''}); the UI cannot start"
        )
    _viser_fixes.apply()
    return StationUi(
        station,
        host=host,
        port=port,
        max_rate_hz=max_rate_hz,
        panel_rate_hz=panel_rate_hz,
        measure=measure,
    )
