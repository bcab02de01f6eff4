"""The controller in its own process: no compile on the command path, the e-stop on its
own path while a plan is computed, a lost controller restarted latched, a lost web tier
stopping the arm. Real processes on the real clock: the assertions are on what the
controller recorded (ticks, modes, reasons), with generous waits and no time bounds."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.cli import main
from app.control.client import ProcessController
from app.errors import ControllerUnavailableError
from app.tables import ActiveTable
from emma import default_model
from emma.control.controller import ControllerSettings, ControllerState, ModeError
from emma.ik.table_ik import TableIK
from emma.tables.table import load_table

MODEL = default_model()
HERE = Path(__file__).resolve().parent
READY_S = 300.0  # a first start on a cold numba cache compiles every kernel


def wait_for(predicate: Callable[[], bool], what: str, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"{what}: not within {timeout_s} s")
        time.sleep(0.02)


@pytest.fixture
def start(committed_tables: Path, tmp_path: Path) -> Iterator[Callable[..., ProcessController]]:
    started: list[ProcessController] = []
    table_path = committed_tables / "default.npz"
    table = load_table(table_path, MODEL)
    active = ActiveTable("default", table_path, table, TableIK(MODEL, table))

    def start(**options: Any) -> ProcessController:
        settings = ControllerSettings(operator_timeout_s=10.0, link_timeout_s=0.5)
        controller = ProcessController(
            MODEL, table=active, data=tmp_path / f"data{len(started)}", settings=settings, **options
        )
        started.append(controller)
        controller.start()
        assert controller.wait_ready(READY_S), controller.health()
        return controller

    yield start
    for controller in started:
        controller.stop()


def moving_teleop(controller: ProcessController) -> ControllerState:
    controller.set_mode("teleop")
    tick = controller.set_joint_targets({"mast_roll": math.radians(90.0)})
    return controller.wait_state(tick + 5, timeout_s=10.0, until=lambda s: s.dq_commanded.any())


def test_the_first_commands_after_ready_compile_nothing(
    start: Callable[..., ProcessController],
) -> None:
    controller = start()
    controller.set_mode("robotic")
    tcp = controller.state.tcp_commanded_ft
    tick = controller.set_target([tcp[0] + 1.0, tcp[1], tcp[2] - 0.5])
    controller.wait_state(tick + 25, timeout_s=10.0)
    # A sweep: a raster of points (a task's path, its pause and its stop) compiles nothing.
    x, y, z = (float(v) for v in tcp)
    raster = [[x + dx, y + dy, z - 1.0] for dy in (0.0, 0.5) for dx in np.linspace(0, 2, 9)]
    tick = controller.start_sweep(raster)
    controller.wait_state(tick + 25, timeout_s=10.0)
    controller.pause_task()
    tick = controller.cancel_task()
    controller.wait_state(tick + 25, timeout_s=10.0)
    # Servo jogs in each frame, let go: the look-ahead, the fan, the frames' turns.
    for frame in ("tank", "cylindrical", "tool"):
        answer = controller.servo([0.2, 0.1, -0.1], frame=frame, gripper_rad_s=0.05)
        assert answer.jog >= 1
        controller.wait_state(answer.tick + 10, timeout_s=10.0)
    answer = controller.servo([0.0, 0.0, 0.0])
    controller.wait_state(answer.tick + 25, timeout_s=10.0)
    controller.set_mode("teleop")
    tick = controller.jog({"mast_roll": 0.05})
    controller.wait_state(tick + 25, timeout_s=10.0)
    report = controller.inspect()
    assert report.pid == controller.health().pid != os.getpid()
    assert report.specializations_after_ready == 0
    assert report.web_modules == ()  # the loop's process has no web framework in it


def test_an_estop_while_a_slow_plan_is_computed_latches_and_the_plan_is_dropped(
    start: Callable[..., ProcessController],
) -> None:
    controller = start(plan_delay_s=2.0)
    controller.set_mode("robotic")
    tcp = controller.state.tcp_commanded_ft
    outcome: list[BaseException | int] = []

    def send_target() -> None:
        try:
            outcome.append(controller.set_target([tcp[0] + 1.0, tcp[1], tcp[2]]))
        except BaseException as error:
            outcome.append(error)

    planning = threading.Thread(target=send_target)
    planning.start()
    time.sleep(0.3)  # the target is (almost surely) being planned now; either way holds
    tick = controller.estop("test")
    latched = controller.wait_state(tick, timeout_s=10.0, until=lambda s: s.estopped)
    assert latched.estopped and latched.mode == "stopped"
    assert planning.is_alive(), "the e-stop latched while the plan was still being computed"
    planning.join(30.0)
    # Dropped as stale (or, had it not reached the planner yet, refused as latched).
    assert isinstance(outcome[0], ModeError), outcome
    after = controller.wait_state(latched.tick + 50, timeout_s=10.0)
    assert after.path_ft is None and after.target_ft is None and not after.dq_commanded.any()
    assert after.late_ticks == 0 or after.worst_period_s < 1.0  # the loop kept ticking


def test_a_killed_controller_is_reported_and_comes_back_stopped_and_latched(
    start: Callable[..., ProcessController],
) -> None:
    controller = start()
    before = moving_teleop(controller)
    pid = controller.health().pid
    assert pid is not None
    os.kill(pid, signal.SIGKILL)
    wait_for(lambda: controller.health().restarts == 1, "the loss noticed")
    assert "exited (code -9)" in str(controller.health().last_loss)
    wait_for(lambda: controller.health().status == "running", "the restart", READY_S)
    state = controller.wait_state(-1, timeout_s=10.0, until=lambda s: s.estopped)
    assert state.mode == "stopped" and state.estopped and not state.dq_commanded.any()
    assert any("controller restarted after a loss" in r for r in state.stop_reasons)
    # From where the arm was, not from home; no mode may start motion until a reset.
    assert abs(state.q_measured[0] - before.q_measured[0]) < math.radians(30.0)
    with pytest.raises(ModeError, match="e-stop is latched"):
        controller.set_mode("teleop")
    assert controller.health().pid != pid


def test_a_hung_controller_is_killed_and_restarted_latched(
    start: Callable[..., ProcessController],
) -> None:
    controller = start()
    pid = controller.health().pid
    assert pid is not None
    os.kill(pid, signal.SIGSTOP)
    wait_for(lambda: controller.health().restarts == 1, "the hang noticed")
    assert "hung" in str(controller.health().last_loss)
    with pytest.raises(ControllerUnavailableError):
        controller.set_mode("teleop")
    wait_for(lambda: controller.health().status == "running", "the restart", READY_S)
    assert controller.wait_state(-1, timeout_s=10.0, until=lambda s: s.estopped).estopped


def web_tier(data: Path, table: Path, log: Path) -> tuple[subprocess.Popen[str], int]:
    """The stand-in web tier with the arm moving; returns it and its controller's pid."""
    process = subprocess.Popen(
        [sys.executable, str(HERE / "_web_tier.py"), str(data), str(table)],
        stdout=subprocess.PIPE,
        stderr=log.open("w"),
        text=True,
    )
    assert process.stdout is not None
    line = process.stdout.readline()
    if not line.startswith("MOVING"):
        process.kill()
        pytest.fail(f"the web tier did not start: {line!r}\n{log.read_text()}")
    return process, int(line.split()[1])


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie (exited, not yet reaped by init) counts as gone.
    with open(f"/proc/{pid}/stat") as stat:
        return stat.read().split()[2] != "Z"


def test_a_killed_web_tier_stops_the_moving_arm_and_the_controller_exits(
    committed_tables: Path, tmp_path: Path
) -> None:
    log = tmp_path / "web-tier.log"
    process, controller_pid = web_tier(tmp_path / "data", committed_tables / "default.npz", log)
    process.kill()
    process.wait(10)
    wait_for(lambda: not alive(controller_pid), "the orphaned controller exiting")
    text = log.read_text()
    assert re.search(r"tick \d+: link lost: the station's process is gone", text), text
    assert re.search(r"exiting \(the station is gone\): tick \d+, mode stopped, arm at rest", text)


def test_a_frozen_web_tier_stops_the_moving_arm_after_the_link_timeout(
    committed_tables: Path, tmp_path: Path
) -> None:
    log = tmp_path / "web-tier.log"
    process, controller_pid = web_tier(tmp_path / "data", committed_tables / "default.npz", log)
    try:
        process.send_signal(signal.SIGSTOP)  # alive, pipes open, silent
        wait_for(lambda: "link lost" in log.read_text(), "the link loss noticed")
        text = log.read_text()
        assert re.search(r"tick \d+: link lost: the station was silent for \d+\.\d\d s", text)
    finally:
        process.send_signal(signal.SIGCONT)
        process.kill()
        process.wait(10)
    wait_for(lambda: not alive(controller_pid), "the controller exiting")


def test_emma_estop_reaches_the_controller_without_the_web_tier(
    start: Callable[..., ProcessController],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    controller = start()
    moving_teleop(controller)
    assert main(["estop", "--data", str(tmp_path / "data0"), "--reason", "test"]) == 0
    assert "e-stop latched by the controller" in capsys.readouterr().out
    state = controller.wait_state(-1, timeout_s=10.0, until=lambda s: s.estopped)
    assert any(r.startswith("e-stop (test) by ") for r in state.stop_reasons)
    assert main(["estop", "--data", str(tmp_path / "nobody")]) == 1
    assert "no controller serves" in capsys.readouterr().err


def test_a_new_world_reaches_the_controller_process_and_survives_its_restart(
    start: Callable[..., ProcessController],
) -> None:
    from emma.arm.tank import Cylinder
    from emma.world.file import World

    controller = start()
    before = controller.wait_state(-1, timeout_s=10.0).tank_clearance_ft
    pipe = Cylinder("pipe", (16.0, 2.5, 0.0), (16.0, 2.5, 10.0), 0.5)  # by the arm at home
    model = World(name="with-pipe", objects=(pipe,)).model(MODEL)
    why = "the active table was trained for another world"
    tick = controller.set_world(model, None, why)
    near = controller.wait_state(tick, timeout_s=10.0).tank_clearance_ft
    assert near < before - 1.0
    # Its ticks compile nothing (the warm-up covered the contents' kernels): none is late.
    controller.set_mode("teleop")
    tick = controller.jog({"mast_roll": 0.05})
    controller.wait_state(tick + 25, timeout_s=10.0)
    controller.set_mode("stopped")
    assert controller.inspect().specializations_after_ready == 0
    assert controller.health().restarts == 0
    controller.set_mode("robotic")
    with pytest.raises(ModeError, match=why):
        controller.set_target((25.0, 0.0, 16.0))
    tick = controller.set_mode("stopped")
    here = controller.wait_state(tick, timeout_s=10.0, until=lambda s: s.at_rest)
    pid = controller.health().pid
    assert pid is not None
    os.kill(pid, signal.SIGKILL)
    wait_for(lambda: controller.health().restarts == 1, "the loss noticed")
    wait_for(lambda: controller.health().status == "running", "the restart", READY_S)
    state = controller.wait_state(-1, timeout_s=10.0, until=lambda s: s.estopped)
    assert abs(state.tank_clearance_ft - here.tank_clearance_ft) < 0.05  # the pipe is there
    controller.reset()
    controller.set_mode("robotic")
    with pytest.raises(ModeError, match=why):
        controller.set_target((25.0, 0.0, 16.0))


def test_the_web_tiers_state_and_stream_say_the_controller_is_lost(
    make_settings: Callable[..., Any],
) -> None:
    import signal

    from _station_helpers import signed_in_client

    from app.station import Station

    station = Station(make_settings())
    try:
        station.start()
        assert station.wait_ready(300.0)
        with signed_in_client(station, "viewer") as client:
            assert client.get("/api/v1/state").status_code == 200
            pid = station.controller_health().pid
            assert pid is not None
            os.kill(pid, signal.SIGKILL)
            deadline = time.monotonic() + 10
            while station.controller_health().status == "running":
                assert time.monotonic() < deadline
                time.sleep(0.02)
            answer = client.get("/api/v1/state")
            if station.controller_health().status in ("lost", "restarting"):
                assert answer.status_code == 503
            with client.stream("GET", "/api/v1/state/stream", params={"rate_hz": 50}) as events:
                kinds = []
                for line in events.iter_lines():
                    if line.startswith("event:"):
                        kinds.append(line.split(":", 1)[1].strip())
                    if "state" in kinds:
                        break
            if kinds[0] == "unavailable":
                assert kinds[-1] == "state"  # then the states again, once it is back
    finally:
        station.close()
