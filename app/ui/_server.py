"""The viser server of the station: scene, one panel per browser, the operator rule, and
the loop that carries controller state to the browsers.

Threads: the controller's tick only drops its state in a mailbox (`_on_state`, a few
microseconds); the UI thread (`_run`) turns the latest state into one atomic scene update
at most `max_rate_hz` times a second and refreshes the panels at `panel_rate_hz`.
viser runs the browsers' callbacks in its thread pool; they call the station's objects.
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
from app.errors import ControlNotHeldError, ControlRequestError
from app.ui import _view, _viser_fixes
from app.ui._admission import Admission, close_client
from app.ui._camera import GRIPPER_FOV_RAD, camera_pose, gripper_camera, side_on_stale
from app.ui._control import ControlRequests
from app.ui._lag import LagMeter
from app.ui._panel import OperatorPanel, audit_markdown
from app.ui._pending import Pending, joint_pending, target_pending
from app.ui._probe import LivenessProbe, ProbeTarget, viser_round_trip
from app.ui._scene import StationScene
from app.ui._view import Mode, StationView
from app.ui._world import WorldPanel
from app.worlds import object_params
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT, INDEPENDENT_JOINT_NAMES

if TYPE_CHECKING:
    from app.control.port import ControllerHealth
    from app.station import ActiveTable, Station
    from app.worlds import WorldChange
    from emma.arm.tank import Obstacle
    from emma.control.controller import ControllerState
    from emma.motion.sweep import SweepPlan

TARGET_NAME = "/target"
OPERATOR_PREFIX = "browser-"
GIZMO_PX = 110.0
"""Size of the target gizmo on screen (pixels): the same at every zoom."""
AUDIT_PERIOD_S = 2.0
"""How often the panels of engineers and admins redraw the latest audit records."""
AUDIT_LINES = 8
CAMERA_FPS = 3.0
"""The gripper camera's pictures a second (each rendered by the browser's own page)."""
CAMERA_WIDTH, CAMERA_HEIGHT = 240, 180
CAMERA_TIMEOUT_S = 3.0
CAMERA_BACKOFF_MAX_S = 30.0
"""A page that renders no picture is asked again after 1, 2, 4 ... s, at most this."""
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
PROBE_PERIOD_S = 0.25
"""How often the holder's page is asked for a round trip (each answer is a heartbeat)."""
PROBE_SYNC_S = 0.1
"""How often the UI checks which page to probe, and sends the at-rest heartbeat."""
RIGHTS_PERIOD_S = 0.5
"""How often each browser's sign-in is checked again (a removed user, a lowered role, a
signed-out or expired session): its tab is told and dropped within a second."""
RIGHTS_CLOSE_CODE = 4001
"""The websocket close code of a browser whose rights changed (the page then reloads: to
the login page, or the UI for its new role)."""
REST_BEFORE_UNPROBED_S = 0.5
"""The arm rests this long (no path, no jog) before the holder's page is no longer probed."""
SNAP_TRIES = 3
"""A refused gizmo target is moved to the nearest reachable point the refusal names: tries
at most (each refusal of that point names its own nearest)."""
EDGE_NOTE = (
    "{distance_ft:.2f} ft beyond the table's trained cells (extrapolated: "
    "expect more joint motion per inch)"
)
"""The panel's note for a target the IK answers beyond the table's reached cells."""


def operator_id(client_id: int) -> str:
    """The operator id the controller sees for viser client `client_id`."""
    return f"{OPERATOR_PREFIX}{client_id}"


@dataclass
class _Session:
    """One connected browser: its panel and its own target gizmo."""

    client: viser.ClientHandle
    panel: OperatorPanel
    gizmo: viser.TransformControlsHandle
    world: WorldPanel | None = None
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
        self._probe: LivenessProbe | None = None
        self._probed: str | None = None
        self.lag = LagMeter()
        """How late the station itself runs (never counted against a browser)."""
        self._answered = (time.monotonic(), 0.0)
        self._rest_since: float | None = None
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
        # Its own thread, so a slow scene update never delays the operator's watchdog.
        self._beat = threading.Thread(target=self._probe_loop, name="emma-ui-probe", daemon=True)
        self._beat.start()
        self._camera_wake = threading.Event()
        self._camera = threading.Thread(
            target=self._camera_loop, name="emma-ui-camera", daemon=True
        )
        self._camera.start()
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
        self._beat.join(timeout=5.0)
        self._camera_wake.set()
        self._camera.join(timeout=5.0)
        self._rights.join(timeout=5.0)
        self._probe_page(None)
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
        session = _Session(client=client, panel=panel, gizmo=gizmo, identity=identity, world=world)
        gizmo.on_update(lambda event: self._on_gizmo(session, event))
        # Drawn once before the UI thread knows the session (one thread per panel).
        self._refresh_panel(session, self._build_view(self._latest))
        with self._lock:
            self._sessions[client.client_id] = session
        door = self._station.door
        if door is not None:  # its presses take the door's lane (`app.door._ui`)
            door.estop_button(panel.estop_uuid, present=True)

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
        if self._probed == me:
            self._probe_page(None)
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

    def _probe_loop(self) -> None:
        # While the arm moves (or may move without a new command: a path, a jog stream),
        # the holder's page is probed, and it is alive while its own silence (the time
        # since its last answer, less what the station itself ran late meanwhile: its
        # threads, its event loops) stays under operator_timeout_s: the station heartbeats
        # the controller for it, and else stops the arm saying how long the page was
        # silent. At rest nothing moves until the page commands (a command is a heartbeat
        # too), so a connected page counts as alive: the probe's round trips cost the page
        # a frame each, and a page drawn by software (no GPU) would otherwise draw all the
        # time.
        while not self._stopping.wait(PROBE_SYNC_S):
            holder = self._holder()
            connected = holder is not None and self._session_of(holder) is not None
            want = holder if connected and self._motion_possible() else None
            if want != self._probed:
                self._probe_page(want)
            if connected and want is None and holder is not None:
                self._controller.operator_heartbeat(holder)
            elif want is not None:
                self._judge(want)

    def page_silence_s(self) -> tuple[float, float]:
        """The probed page's own silence (s) and how late the station ran meanwhile (s)."""
        answered_at, late_then = self._answered
        excused = self.lag.late_s - late_then
        return max(0.0, time.monotonic() - answered_at - excused), excused

    def _judge(self, me: str) -> None:
        silent, excused = self.page_silence_s()
        timeout = self._station.settings.operator_timeout_s
        if silent < timeout:
            self._controller.operator_heartbeat(me)
            return
        self._controller.operator_disconnected(
            me,
            f"operator lost: {me} silent for {silent:.2f} s (the station's own "
            f"{excused:.2f} s late meanwhile not counted)",
        )

    def _motion_possible(self) -> bool:
        """Whether the arm moves or may move without a new command (with a short hold
        after it comes to rest, so that probing does not flap)."""
        state = self._latest
        if not state.at_rest or state.path_ft is not None or state.jog is not None:
            self._rest_since = None
            return True
        now = time.monotonic()
        if self._rest_since is None:
            self._rest_since = now
        return now - self._rest_since < REST_BEFORE_UNPROBED_S

    def _probe_page(self, me: str | None) -> None:
        """Probe the page of browser `me` (stop probing the previous one), or none."""
        with self._lock:
            if self._probe is not None:
                self._probe.stop()
                self._probe = None
            self._probed = None
            session = next((s for s in self._sessions.values() if s.me == me), None)
            if me is None or session is None:
                return
            round_trip: ProbeTarget | None = viser_round_trip(session.client)
            if round_trip is None:  # a viser without the round trip: connected counts
                round_trip = _connected_round_trip
            self._probed = me
            self._answered = (time.monotonic(), self.lag.late_s)  # a full timeout to answer
            timeout_s = self._station.settings.operator_timeout_s
            self._probe = LivenessProbe(
                round_trip,
                on_answer=lambda rtt_s: self._on_probe_answer(me, rtt_s),
                period_s=min(PROBE_PERIOD_S, timeout_s / 4.0),
                # An answer that comes late because the station was late still counts.
                timeout_s=2.0 * timeout_s,
            )

    def _on_probe_answer(self, me: str, rtt_s: float) -> None:
        self._answered = (time.monotonic(), self.lag.late_s)
        self._controller.operator_heartbeat(me)
        if self.stats is not None:
            self.stats.probe_rtt_s.append(rtt_s)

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
        self._camera_wake.set()
        return None

    def _camera_loop(self) -> None:
        """Each browser that asked for it gets a picture from the gripper camera, rendered
        by its own page, at most `CAMERA_FPS` a second, one request at a time. A page that
        does not render in time (software WebGL on a loaded machine) is asked again only
        after a back-off that doubles, up to `CAMERA_BACKOFF_MAX_S`: the camera never
        floods a slow page, and its panel says why there is no picture."""
        while not self._stopping.is_set():
            with self._lock:
                sessions = [s for s in self._sessions.values() if s.camera_on]
            now = time.monotonic()
            due = [s for s in sessions if s.camera_next <= now]
            if not sessions:
                self._camera_wake.wait(1.0)
                self._camera_wake.clear()
                continue
            started = time.monotonic()
            if due:
                wxyz, position = gripper_camera(np.asarray(self._latest.q_measured), self._model)
            for session in due:
                self._render_camera(session, wxyz, position)
            self._stopping.wait(max(0.05, 1.0 / CAMERA_FPS - (time.monotonic() - started)))

    def _render_camera(self, session: _Session, wxyz: np.ndarray, position: np.ndarray) -> None:
        try:
            image = session.client.get_render(
                CAMERA_HEIGHT, CAMERA_WIDTH, wxyz=wxyz, position=position,
                fov=GRIPPER_FOV_RAD, timeout=CAMERA_TIMEOUT_S,
            )  # fmt: skip
        except Exception as error:  # a page that cannot render now: later, and say so
            if self.stats is not None:
                self.stats.camera_failures += 1
            session.camera_failures += 1
            wait = min(CAMERA_BACKOFF_MAX_S, 2.0 ** (session.camera_failures - 1))
            session.camera_next = time.monotonic() + wait
            session.panel.show_camera_note(
                f"*No picture from the gripper camera:* this page did not render one within "
                f"{CAMERA_TIMEOUT_S:g} s ({session.camera_failures} tries; its renderer is "
                f"slow, or the machine is busy). Next try in {wait:g} s."
            )
            log_once(f"gripper camera: {type(error).__name__}: {error}")
            return
        session.camera_failures = 0
        session.camera_next = 0.0
        session.panel.show_gripper_image(image)
        if self.stats is not None:
            self.stats.camera_frames += 1
            self.stats.camera_bytes += int(image.nbytes)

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


def _connected_round_trip(*, timeout_s: float) -> None:
    """The round trip of a viser without one: a connected page always answers (its
    disconnect still stops the arm at once, through `operator_disconnected`)."""


# ---------------------------------------------------------------------- state adapters


@dataclass(frozen=True)
class _SceneInputs:
    q_rad: np.ndarray
    tcp_ft: np.ndarray
    target_ft: np.ndarray | None
    path_ft: np.ndarray | None
    status: Any


def _scene_inputs(state: ControllerState) -> _SceneInputs:
    view = view_from_state(state, holder=None, table_name="")
    return _SceneInputs(
        q_rad=view.q_rad,
        tcp_ft=view.tcp_ft,
        target_ft=view.target_ft,
        path_ft=path_points(state),
        status=view.arm_status,
    )


def joint_targets_deg(state: ControllerState) -> np.ndarray:
    """The 11 independent joint targets in degrees (the teleop sliders' values)."""
    return np.degrees(np.asarray(state.joint_targets, dtype=float))


def _target_key(target_ft: np.ndarray) -> tuple[float, ...]:
    """A target rounded to 1e-4 ft: the ghost is solved once per key."""
    return tuple(np.round(np.asarray(target_ft, dtype=float), 4))


def path_points(state: ControllerState) -> np.ndarray | None:
    """The planned path's waypoints (M, 3) ft, or None."""
    return None if state.path_ft is None else np.asarray(state.path_ft, dtype=float)


def view_from_state(
    state: ControllerState,
    *,
    holder: str | None,
    table_name: str,
    table_names: tuple[str, ...] = (),
    jobs: tuple[_view.JobView, ...] = (),
    workspace_note: str | None = None,
    edge_note: str | None = None,
    asking: tuple[str, ...] = (),
    controller_lost: str | None = None,
    pending: Pending | None = None,
    resync_sliders: bool = False,
) -> StationView:
    """The controller state in the UI's words and units."""
    mode: Mode = state.mode
    q_rad = np.asarray(state.q_measured, dtype=float)
    tcp = np.asarray(state.tcp_ft, dtype=float)
    target = None if state.target_ft is None else np.asarray(state.target_ft, dtype=float)
    if mode == "teleop":
        q11_deg = joint_targets_deg(state)
    else:
        q11_deg = np.degrees(q_rad[list(FIRST_JOINT_OF_INDEPENDENT)])
    limits = tuple(str(s) for s in state.limits)
    if workspace_note:
        limits = (*limits, workspace_note)
    return StationView(
        mode=mode,
        q_rad=q_rad,
        q11_deg=q11_deg,
        tcp_ft=tcp,
        target_ft=target,
        tcp_to_target_ft=None if target is None else float(np.linalg.norm(target - tcp)),
        ik_error_ft=state.ik_error_ft,
        speed_scale=float(state.speed_scale),
        estopped=bool(state.estopped),
        stopped_by=tuple(str(s) for s in state.stop_reasons),
        limits=limits,
        fault=state.fault,
        holder=holder,
        table_name=table_name,
        table_names=table_names,
        jobs=jobs,
        asking=asking,
        controller_lost=controller_lost,
        pending_text=None if pending is None else pending.text,
        pending_owner=None if pending is None else pending.owner,
        resync_sliders=resync_sliders,
        tank_clearance_ft=float(state.tank_clearance_ft),
        edge_note=edge_note,
    )


_LOGGED: set[str] = set()


def log_once(message: str) -> None:
    """Print a UI problem once (a page that cannot render would say it 3 times a second)."""
    if message not in _LOGGED:
        _LOGGED.add(message)
        print(f"emma ui: {message}", file=sys.stderr)


def step_point(base_ft: np.ndarray, axis: str, step_ft: float) -> np.ndarray:
    """`base_ft` (3,) moved `step_ft` along x, y, z, radially from the mast, or along the
    arc round the mast at its radius ("around the mast")."""
    point = np.asarray(base_ft, dtype=float).copy()
    if axis in ("x", "y", "z"):
        point["xyz".index(axis)] += step_ft
        return point
    radius = float(math.hypot(point[0], point[1]))
    angle = math.atan2(point[1], point[0])
    if axis == "radial":
        radius = max(radius + step_ft, 0.0)
    elif axis == "around the mast":
        angle += step_ft / max(radius, 1e-6)
    else:
        raise ValueError(f"axis {axis!r} is not x, y, z, radial or around the mast")
    point[0], point[1] = radius * math.cos(angle), radius * math.sin(angle)
    return point


def controller_lost(health: ControllerHealth) -> str | None:
    """The banner's words for a controller that is not running, or None when it is."""
    if health.status not in ("lost", "restarting"):
        return None
    return f"{health.last_loss}; it restarts stopped, with the e-stop latched"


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
