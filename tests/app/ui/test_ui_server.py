"""The UI's rules without a browser: one operator with requests, the e-stop from anyone,
the probe of the holder's page, snapping, and training jobs cancelled through the station."""

import contextlib
import io
import socket
import threading
import time
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from app.access.roles import Identity
from app.settings import load_settings
from app.station import Station
from app.ui import start_ui
from app.ui._commands import _Commands, operator_id
from app.ui._server import _Session


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(predicate, what: str, timeout_s: float = 15.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"{what} did not happen within {timeout_s} s"
        time.sleep(0.02)


class _FakePage:
    """Stands for a connected browser: a viser-like client whose page answers the probe's
    round trip (`local_storage.get_item`) while `alive`, and a panel that draws nothing."""

    def __init__(self, client_id: int) -> None:
        self.alive = threading.Event()
        self.alive.set()
        self.client = SimpleNamespace(
            client_id=client_id, local_storage=SimpleNamespace(get_item=self._get_item)
        )
        self.panel = SimpleNamespace(
            refresh=lambda view: None,
            tell=lambda *a: None,
            say=lambda *a: None,
            audit_text=None,
            previews_every_drag=False,
        )
        self.gizmo = SimpleNamespace(position=np.zeros(3))

    def _get_item(self, key: str, timeout: float | None = None) -> str | None:
        if not self.alive.wait(timeout) or not self.alive.is_set():
            raise TimeoutError("the page did not answer")
        return None


@pytest.fixture(scope="module")
def ui(tmp_path_factory):
    # The UI's threads run on the real clock: a 3-s operator watchdog (not 1 s) keeps a
    # thread starved on a loaded machine from looking like a frozen page.
    settings = load_settings(
        data=tmp_path_factory.mktemp("ui"), ui=False, operator_timeout_s=3.0, eager_workers=False
    )
    station = Station(settings)
    station.start()
    with contextlib.redirect_stdout(io.StringIO()):
        handle = start_ui(station, port=_free_port())
    yield handle
    with contextlib.redirect_stdout(io.StringIO()):
        handle.stop()
    station.close()


@pytest.fixture
def connect(ui):
    """connect(client_id) -> a `_FakePage` the UI knows as a connected browser (the UI
    probes it while it holds control, so its control lasts past the 1 s watchdog)."""
    added: list[int] = []

    def connect(client_id: int, role: str = "operator") -> _FakePage:
        page = _FakePage(client_id)
        identity = Identity(f"user{client_id}", role, "session", f"browser-{client_id}")  # type: ignore[arg-type]
        session = _Session(
            client=page.client, panel=page.panel, gizmo=page.gizmo, identity=identity
        )  # type: ignore[arg-type]
        with ui._lock:
            ui._sessions[client_id] = session
        added.append(client_id)
        return page

    yield connect
    with ui._lock:
        for client_id in added:
            ui._sessions.pop(client_id, None)


@pytest.fixture
def commands(ui):
    yield _Commands(ui)
    # Each test leaves the station stopped, at rest, with nobody holding control.
    controller = ui._controller
    holder = controller.operator
    if holder is not None:
        ui.requests.decline(holder)
        controller.set_mode("stopped", client_id=holder)
        controller.release_operator(holder)
    _wait(lambda: controller.state.at_rest, "the arm at rest")
    if controller.state.estopped:
        controller.reset()


def test_only_the_holder_commands_and_anyone_may_estop(ui, commands, connect):
    controller = ui._controller
    connect(1)
    connect(2)
    connect(3, "viewer")
    # A viewer is refused by the role policy, in the REST API's words.
    assert commands.take_control(3) == (
        "taking control needs the role operator or higher; user3 is viewer"
    )
    assert commands.take_control(1) is None
    assert controller.operator == operator_id(1)
    refused = commands.set_mode(2, "teleop")
    assert refused is not None and "holds control" in refused
    assert commands.set_mode(1, "teleop") is None
    _wait(lambda: controller.state.mode == "teleop", "teleop mode")
    assert commands.estop(3) is None  # a viewer's e-stop too
    _wait(lambda: controller.state.estopped, "the e-stop")
    assert any("browser-3 (user3)" in reason for reason in controller.state.stop_reasons)
    assert controller.state.mode == "stopped"
    assert commands.release_control(1) is None
    assert controller.operator is None


def test_a_watcher_asks_the_holder_who_hands_control_over(ui, commands, connect):
    controller = ui._controller
    connect(1)
    connect(2)
    assert commands.take_control(1) is None
    # Browser 2 asks: browser 1 keeps control until it releases.
    assert commands.take_control(2) is None
    assert controller.operator == operator_id(1)
    assert ui.requests.asking() == (operator_id(2),)
    view = ui._build_view(controller.state)
    assert view.asking == (operator_id(2),) and view.holder == operator_id(1)
    assert "holds control" in (commands.set_mode(2, "teleop") or "")
    assert commands.release_control(1) is None
    assert controller.operator == operator_id(2)
    assert commands.set_mode(2, "teleop") is None
    assert "holds control" in (commands.set_mode(1, "stopped") or "")


def test_the_holder_declines_a_request(ui, commands, connect):
    controller = ui._controller
    connect(1)
    connect(2)
    commands.take_control(1)
    commands.take_control(2)
    assert commands.decline_requests(2) is not None
    assert commands.decline_requests(1) is None
    assert ui.requests.asking() == ()
    assert commands.release_control(1) is None
    assert controller.operator is None


def test_the_holders_page_is_probed_and_its_silence_stops_the_arm(ui, commands, connect):
    controller = ui._controller
    page = connect(90)
    assert commands.take_control(90) is None
    assert commands.set_mode(90, "teleop") is None
    _wait(lambda: controller.state.mode == "teleop", "teleop mode")
    # At rest the connected page is not probed: nothing moves until it commands.
    time.sleep(0.8)
    assert ui.watch.probed is None and controller.operator == operator_id(90)
    # A long move of the mast (10 deg/s): while the arm moves, the page is probed.
    mast_deg = float(np.degrees(controller.state.joint_targets[0]))
    goal_deg = mast_deg + 60.0 if mast_deg < 100.0 else mast_deg - 60.0
    assert commands.set_joint_target(90, 0, goal_deg) is None  # a 60-degree move: held
    assert ui._pending is not None and controller.state.at_rest
    assert commands.go(90) is None
    _wait(lambda: ui.watch.probed == operator_id(90), "the probe of the holder's page")
    time.sleep(1.5)  # the page's answers keep control
    assert controller.operator == operator_id(90)
    assert controller.state.mode == "teleop" and not controller.state.at_rest
    page.alive.clear()  # the tab freezes, its websocket still open
    _wait(lambda: controller.operator is None, "the watchdog", timeout_s=30.0)
    _wait(lambda: controller.state.mode == "stopped", "the controlled stop")
    state = controller.state
    assert any(f"{operator_id(90)} silent" in reason for reason in state.stop_reasons)
    # The silence is the page's own: what the station ran late meanwhile is not counted.
    assert any("not counted" in reason for reason in state.stop_reasons)
    _wait(lambda: ui.watch.probed is None, "the probe's end")


def test_a_target_outside_the_workspace_snaps_to_the_nearest_reachable_point(ui, commands, connect):
    controller = ui._controller
    connect(3)
    assert commands.take_control(3) is None
    assert commands.set_mode(3, "robotic") is None
    outside = np.array([39.0, 0.0, 12.0])  # beyond the tank's wall: no arm reaches it
    message = ui._commands_call(3, "target", "motion", {}, lambda me: ui._send_target(outside, me))
    assert message is None
    _wait(lambda: controller.state.target_ft is not None, "a target")
    target = controller.state.target_ft
    assert target is not None and not np.allclose(target, outside)
    note = ui._snap_note(target)
    assert note is not None and "moved into the workspace" in note
    # The UI thread draws the ghost there, in the snapped colour.
    _wait(lambda: ui.scene.ghost.visible and ui.scene._ghost_snapped, "the snapped ghost")


def test_a_target_beyond_the_trained_cells_is_taken_and_the_panel_says_so(ui, commands, connect):
    controller = ui._controller
    connect(4)
    assert commands.take_control(4) is None
    assert commands.set_mode(4, "robotic") is None
    # By the mast, 0.6 ft beyond the default table's reached cells: reachable, extrapolated.
    phi = 1.1
    beyond = np.array([16.4 * np.cos(phi), 16.4 * np.sin(phi), 14.89])
    assert ui._station.active_table.ik.solve(beyond[None]).extrapolated[0]
    message = ui._commands_call(4, "target", "motion", {}, lambda me: ui._send_target(beyond, me))
    assert message is None
    _wait(lambda: controller.state.target_ft is not None, "a target")
    target = controller.state.target_ft
    assert target is not None and np.allclose(target, beyond)  # taken as it is, not snapped
    assert ui._snap_note(target) is None
    # Once the UI thread has drawn its ghost, the panel's readout names the distance; it
    # is not a limit (the arm is not limited by it).
    _wait(lambda: ui._edge_note(target) is not None, "the note beyond the trained cells")
    view = ui._build_view(controller.state)
    assert view.edge_note is not None
    assert view.edge_note.startswith("0.60 ft beyond the table's trained cells")
    assert view.edge_note not in view.limits
    # A target inside the reached cells has no note.
    inside = np.array([25.0 * np.cos(phi), 25.0 * np.sin(phi), 12.0])
    ui._send_target(inside, operator_id(4))
    _wait(lambda: np.allclose(controller.state.target_ft, inside), "the target inside")
    _wait(lambda: ui._ghost_key == tuple(np.round(inside, 4)), "its ghost")
    assert ui._build_view(controller.state).edge_note is None


LONG_JOB = {"grid": {"kind": "plane", "spacing_ft": 3}}


def test_training_jobs_are_cancelled_through_the_station(ui, commands, connect):
    jobs = ui._station.jobs
    connect(4, "engineer")
    connect(5, "engineer")
    assert commands.take_control(4) is None
    assert commands.start_training(5, {"name": "ui-refused", **LONG_JOB}) is not None
    assert commands.start_training(4, {"name": "ui-running", **LONG_JOB}) is None
    assert commands.start_training(4, {"name": "ui-queued", **LONG_JOB}) is None
    by_name = {r.name: r for r in jobs.records()}
    running, queued = by_name["ui-running"], by_name["ui-queued"]
    # A watcher's cancel is refused; the holder's goes to the same runner as the API.
    assert "holds control" in (commands.cancel_job(5, queued.id) or "")
    assert commands.cancel_job(4, queued.id) is None
    assert jobs.get(queued.id).status == "cancelled"
    assert commands.cancel_job(4, running.id) is None
    assert jobs.get(running.id).cancel_requested
    _wait(lambda: jobs.get(running.id).status == "cancelled", "the running job's end", 60.0)
    # The panel lists both with how they ended; a finished job has no cancel.
    ui._dirty_jobs = True
    listed = {job.name: job for job in ui._build_view(ui._controller.state).jobs}
    assert listed["ui-queued"].text.startswith("cancelled")
    assert listed["ui-running"].text.startswith("cancelled")
    assert not listed["ui-running"].cancellable
    refused = commands.cancel_job(4, "no-such-job")
    assert refused is not None


def test_viser_takes_only_the_gateways_ticketed_connections(ui):
    import viser
    import websockets.sync.client

    from app.ui._admission import TICKET_HEADER

    url = f"ws://127.0.0.1:{ui.port}"
    protocol: Any = [f"viser-v{viser.__version__}"]

    def closed_before_any_message(headers: dict[str, str]) -> bool:
        connection = websockets.sync.client.connect(
            url, subprotocols=protocol, additional_headers=headers
        )
        with connection:
            try:
                connection.recv(timeout=10)
            except websockets.exceptions.ConnectionClosed as closed:
                return closed.rcvd is not None and closed.rcvd.code == 1008
        return False

    # A process on this machine that finds viser's loopback port gets nothing.
    assert closed_before_any_message({})
    ticket = ui.admission.issue(Identity("vic", "viewer", "session"))
    assert closed_before_any_message({TICKET_HEADER: "not-a-ticket"})
    assert closed_before_any_message({TICKET_HEADER: ticket + "x"})
    # The gateway's fresh ticket gets the scene, once.
    with websockets.sync.client.connect(
        url, subprotocols=protocol, additional_headers={TICKET_HEADER: ticket}
    ) as good:
        assert good.recv(timeout=10)
    assert closed_before_any_message({TICKET_HEADER: ticket})


def test_a_viewer_is_refused_in_the_ui_and_in_rest_with_the_same_reason(ui, commands, connect):
    from fastapi.testclient import TestClient

    from app.api.main import create_app

    station = ui._station
    connect(11, "viewer")  # signed in as user11, a viewer
    station.access.add_user("user11", "viewer", None)
    token = station.access.create_token("user11")
    in_ui = commands.set_mode(11, "teleop")
    headers = {"Authorization": f"Bearer {token}", "host": "127.0.0.1"}
    with TestClient(create_app(station), headers=headers) as rest:
        in_rest = rest.put("/api/v1/mode", json={"mode": "teleop"}).json()["detail"]
    assert (
        in_ui == in_rest == "commanding motion needs the role operator or higher; user11 is viewer"
    )
    station.audit.flush()
    refused = station.audit.query(user="user11", kind="mode")
    assert [(r.source, r.outcome, r.client) for r in refused][-1][:2] == ("ui", "refused")
    assert {r.source for r in refused} == {"ui", "rest"}


def _gizmo_event(client_id: int, point: Any, phase: str = "end") -> Any:
    return SimpleNamespace(
        client=SimpleNamespace(client_id=client_id),
        target=SimpleNamespace(position=np.asarray(point, dtype=float)),
        phase=phase,
    )


def test_a_far_gizmo_target_waits_for_go_and_cancel_leaves_the_arm_at_rest(ui, commands, connect):
    controller = ui._controller
    connect(21)
    assert commands.take_control(21) is None
    assert commands.set_mode(21, "robotic") is None
    _wait(lambda: controller.state.mode == "robotic", "robotic mode")
    session = ui._sessions[21]
    tcp = np.asarray(controller.state.tcp_commanded_ft)
    far = tcp + np.array([4.0, 0.0, 0.0])  # over confirm_distance_ft (3 ft)
    ui._on_gizmo(session, _gizmo_event(21, far))
    pending = ui._pending
    assert pending is not None and pending.kind == "target" and pending.owner == operator_id(21)
    assert pending.text.startswith("4.00 ft") and "about" in pending.text
    view = ui._build_view(controller.state)
    assert view.pending_owner == operator_id(21) and view.pending_text == pending.text
    time.sleep(0.5)
    assert controller.state.target_ft is None and controller.state.at_rest  # nothing sent
    assert commands.cancel(21) is None
    assert ui._pending is None
    time.sleep(0.3)
    assert controller.state.target_ft is None and controller.state.at_rest
    # Again, and Go: the target is sent, confirmed in the audit trail.
    ui._on_gizmo(session, _gizmo_event(21, far))
    assert commands.go(21) is None
    _wait(lambda: controller.state.target_ft is not None, "the confirmed target")
    np.testing.assert_allclose(controller.state.target_ft, far, atol=1e-6)
    ui._station.audit.flush()
    (record,) = ui._station.audit.query(kind="target", limit=1)
    assert record.params.get("confirmed") is True and record.outcome == "accepted"
    assert commands.go(21) == "Nothing waits for Go from this browser."
    controller.estop("test")
    _wait(lambda: controller.state.estopped and controller.state.at_rest, "the stop")
    controller.reset(client_id=operator_id(21))
    commands.release_control(21)


def test_a_near_drag_follows_live_and_joint_slips_wait_for_go(ui, commands, connect):
    controller = ui._controller
    connect(22)
    assert commands.take_control(22) is None
    assert commands.set_mode(22, "teleop") is None
    _wait(lambda: controller.state.mode == "teleop", "teleop mode")
    start = np.degrees(np.asarray(controller.state.joint_targets, dtype=float))
    # A slip of the mast slider by 143 deg: held, nothing moves.
    assert commands.set_joint_target(22, 0, start[0] + 143.0) is None
    assert ui._pending is not None and ui._pending.kind == "joints"
    assert "mast_roll" in ui._pending.text and "+143.0" in ui._pending.text
    time.sleep(0.3)
    assert controller.state.at_rest
    assert commands.cancel(22) is None
    # A step of exactly the step, at once.
    assert commands.step_joint(22, 1, 1.0) is None
    _wait(
        lambda: abs(np.degrees(controller.state.joint_targets[1]) - (start[1] + 1.0)) < 1e-9,
        "the stage1 target one degree on",
    )
    assert ui._pending is None
    commands.set_mode(22, "stopped")
    commands.release_control(22)


def test_an_engineer_edits_the_world_from_the_ui_and_the_scene_redraws(ui, commands, connect):
    from app.ui._commands import _WorldCommands
    from emma.arm.tank import Box

    world = _WorldCommands(ui)
    told: list[tuple[str, str]] = []
    engineer = connect(1, "engineer")
    engineer.panel.tell = lambda title, text: told.append((title, text))
    connect(2, "operator")
    crate = Box("crate", (-20.0, 5.0, 3.0), (2.0, 3.0, 4.0), 30.0)
    assert "Take control first" in str(world.put_object(1, crate))
    assert commands.take_control(1) is None
    assert world.put_object(1, crate) is None
    assert ui._station.world.object("crate") == crate
    assert told and "crate added" in told[-1][1] and "trained for another world" in told[-1][1]
    _wait(lambda: any(h.name == "/world/crate" for h in ui.scene._contents), "the crate drawn")
    # Robotic mode is refused with the reason; the sweep's plan too.
    plan = world.plan_sweep(1, (18.0, 24.0, -3.0, 3.0), 1.0, 3.0)
    assert isinstance(plan, str) and "trained for another world" in plan
    # An operator may not edit the world (the role policy's words).
    assert commands.release_control(1) is None
    assert commands.take_control(2) is None
    refused = world.delete_object(2, "crate")
    assert refused is not None and "engineer" in refused
    assert commands.release_control(2) is None
    assert commands.take_control(1) is None
    assert world.delete_object(1, "crate") is None  # the undo: the table fits again
    assert ui._station.table_fits and not ui._station.world.objects
    _wait(lambda: not ui.scene._contents, "the crate gone from the scene")
    assert "serves again" in told[-1][1]
    ui._station.audit.flush()
    records = ui._station.audit.query(kind="world", limit=10)
    assert [(r.user, r.outcome) for r in records[:2]] == [
        ("user1", "accepted"),
        ("user2", "refused"),
    ]


def test_a_sweep_runs_from_the_ui_and_pauses_and_stops(ui, commands, connect):
    from app.ui._commands import _WorldCommands

    world = _WorldCommands(ui)
    controller = ui._controller
    connect(1)
    assert commands.take_control(1) is None
    region = (18.0, 24.0, -3.0, 3.0)
    plan = world.plan_sweep(1, region, 1.0, 3.0)
    assert not isinstance(plan, str) and plan.lines == 6
    assert "robotic" in str(world.start_sweep(1, region, 1.0, 3.0))
    assert commands.set_mode(1, "robotic") is None
    _wait(lambda: controller.state.mode == "robotic", "robotic mode")
    assert world.start_sweep(1, region, 1.0, 3.0) is None
    _wait(lambda: controller.state.task is not None and controller.state.task.active, "the sweep")
    assert world.task(1, "pause") is None
    _wait(lambda: controller.state.task.status == "paused", "the pause", 30.0)
    assert world.task(1, "cancel") is None
    _wait(lambda: not controller.state.task.active, "the stop", 30.0)
    assert controller.state.task.note == "cancelled"


def test_the_station_running_late_is_not_blamed_on_the_page(ui, commands, connect):
    """The page's round trips ride on the station's event loop: when that loop is stuck
    (the station, not the browser, is late), the answers come late, and that silence is
    excused; the page keeps control and the arm moves on."""
    import asyncio

    controller = ui._controller
    page = connect(91)
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    ui.lag.watch(loop)

    def through_the_loop(key: str, timeout: float | None = None) -> None:
        # An answer reaches the UI only once the (station's) loop runs.
        asyncio.run_coroutine_threadsafe(asyncio.sleep(0), loop).result(timeout=30)

    page.client.local_storage.get_item = through_the_loop
    assert commands.take_control(91) is None
    assert commands.set_mode(91, "teleop") is None
    _wait(lambda: controller.state.mode == "teleop", "teleop mode")
    mast_deg = float(np.degrees(controller.state.joint_targets[0]))
    goal_deg = mast_deg + 60.0 if mast_deg < 100.0 else mast_deg - 60.0
    assert commands.set_joint_target(91, 0, goal_deg) is None and commands.go(91) is None
    _wait(lambda: ui.watch.probed == operator_id(91), "the probe of the holder's page")
    timeout_s = ui._station.settings.operator_timeout_s
    late_before = ui.lag.late_s
    loop.call_soon_threadsafe(time.sleep, 1.5 * timeout_s)  # the station stuck, not the page
    time.sleep(1.5 * timeout_s + 1.0)
    assert ui.lag.late_s - late_before >= timeout_s  # the meter saw the station's lateness
    assert controller.operator == operator_id(91), controller.state.stop_reasons
    assert controller.state.mode == "teleop"
    loop.call_soon_threadsafe(loop.stop)


def test_a_page_that_renders_no_picture_is_asked_less_and_told_why(ui, connect):
    page = connect(92)
    calls: list[float] = []
    notes: list[str | None] = []

    def get_render(*args: Any, **kwargs: Any) -> Any:
        calls.append(time.monotonic())
        raise TimeoutError("Render request timed out after 3.0s")

    page.client.get_render = get_render
    page.panel.show_camera_note = notes.append
    page.panel.show_gripper_image = lambda image: None
    assert ui.set_gripper_camera(92, True) is None
    time.sleep(4.0)
    assert ui.set_gripper_camera(92, False) is None
    # At 3 pictures a second that would be 12 requests: backing off 1, 2, 4 s, it is 3.
    assert 2 <= len(calls) <= 4, calls
    assert notes and notes[-1] is not None and "No picture from the gripper camera" in notes[-1]
