"""Servo jogging (robotic mode): the TCP pushed along its commanded direction at its speed,
stopped by letting go or by a lapsed command, slowed and stopped at the tank, its contents,
the table's edge and its seams with the reason, and never a joint step past the limiter's
bound. All on a fake clock: the ticks run instantly."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from emma import Controller, ControllerSettings
from emma.arm.clearance import clearance
from emma.arm.model import Model
from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT, N_POSITIONING
from emma.arm.tank import Cylinder, TankConfig
from emma.control.clock import FakeClock
from emma.errors import CommandError, ControlHeldError, ModeError
from emma.ik.table_ik import TableIK
from emma.tables.grid import volume_grid
from emma.tables.table import load_table
from emma.training.trainer import train

DEFAULT_TABLE = Path(__file__).resolve().parents[3] / "tables" / "default.npz"
MODEL = Model()
SETTINGS = ControllerSettings()
DT = 1.0 / 50.0
LINE_IN_PER_FT = 0.1
"""The issue's bound: the TCP within 0.1 in of its commanded line per foot travelled."""


@pytest.fixture(scope="module")
def ik() -> TableIK:
    return TableIK(MODEL, load_table(DEFAULT_TABLE, MODEL))


def at(ik: TableIK, point: tuple[float, float, float], model: Model = MODEL) -> Controller:
    """A controller in robotic mode, its arm on the table's answer at `point`."""
    answer = ik.solve(np.array(point, dtype=float))
    assert bool(answer.ok), answer.reason
    controller = Controller(model, ik, clock=FakeClock(), initial_q=answer.q)
    controller.set_mode("robotic")
    controller.run_ticks(1)
    return controller


def hold(
    controller: Controller,
    velocity: object,
    ticks: int,
    frame: str = "tank",
    *,
    until_held_at_rest: bool = False,
) -> list:
    """Refresh the same servo command every tick for `ticks` ticks (or, with
    `until_held_at_rest`, until the jog is held with the arm at rest for a second); the
    states."""
    states = []
    for _ in range(ticks):
        controller.servo(velocity, frame=frame)
        states.append(controller.run_ticks(1))
        if until_held_at_rest and len(states) > 50:
            last = states[-50:]
            if all(s.servo.held and not np.any(s.dq_commanded) for s in last):
                break
    return states


def line_error_ft(points: np.ndarray, start: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Distance of each point `(N, 3)` from the line through `start` along `direction`."""
    d = direction / np.linalg.norm(direction)
    offset = points - start
    return np.linalg.norm(offset - (offset @ d)[:, None] * d, axis=-1)


@pytest.mark.parametrize(
    ("start", "velocity", "frame"),
    [
        ((20.0, 0.0, 10.0), (0.5, 0.0, 0.0), "tank"),
        ((24.0, 3.0, 14.0), (0.2, -0.3, 0.4), "tank"),
        ((25.0, 0.0, 12.0), (0.0, 0.0, -0.75), "tank"),
        ((22.0, 0.0, 15.0), (-0.4, 0.0, 0.3), "cylindrical"),
    ],
)
def test_a_held_jog_moves_the_tcp_along_its_direction_at_its_speed(
    ik: TableIK, start: tuple[float, float, float], velocity: tuple[float, float, float], frame: str
) -> None:
    controller = at(ik, start)
    p0 = controller.state.tcp_commanded_ft.copy()
    states = hold(controller, velocity, 150, frame)
    speed = float(np.linalg.norm(velocity))
    # Up to speed within the servo's acceleration, then at the commanded speed.
    ramp = math.ceil(speed / SETTINGS.servo_acceleration_ft_s2 / DT) + 1
    tcp = np.array([s.tcp_commanded_ft for s in states])
    steady = np.linalg.norm(np.diff(tcp[ramp:], axis=0), axis=-1) / DT
    assert steady == pytest.approx(speed, rel=1e-6)
    direction = np.asarray(states[-1].servo.commanded_ft_s)
    travelled = float(np.linalg.norm(tcp[-1] - p0))
    assert travelled > 0.9 * speed * (150 - ramp) * DT
    assert line_error_ft(tcp, p0, direction).max() * 12 <= LINE_IN_PER_FT * travelled
    # ... and the measured arm follows it there (the drives' lag), on the same line.
    measured = np.array([s.tcp_ft for s in states])
    assert line_error_ft(measured, p0, direction).max() * 12 <= LINE_IN_PER_FT * travelled
    jog = states[-1].servo
    assert jog.active and jog.held is None and jog.messages == 150
    assert jog.travelled_ft == pytest.approx(travelled, rel=1e-6)


def test_the_around_rate_keeps_the_radius(ik: TableIK) -> None:
    controller = at(ik, (22.0, 0.0, 15.0))
    states = hold(controller, (0.0, 0.5, 0.0), 300, "cylindrical")
    tcp = np.array([s.tcp_commanded_ft for s in states])
    assert np.hypot(tcp[:, 0], tcp[:, 1]) == pytest.approx(22.0, abs=0.005)
    assert tcp[:, 2] == pytest.approx(15.0, abs=1e-6)
    assert math.atan2(tcp[-1, 1], tcp[-1, 0]) == pytest.approx(0.5 * 5.5 / 22.0, rel=0.05)


def test_the_tool_frame_is_the_grippers_as_the_jog_began(ik: TableIK) -> None:
    controller = at(ik, (22.0, 0.0, 12.0))
    from emma.arm.kinematics import tcp_frame

    T_world_tcp = tcp_frame(MODEL.arm, controller.state.q_commanded)
    states = hold(controller, (0.0, 0.0, 0.3), 100, "tool")  # along the gripper's own axis
    assert np.asarray(states[-1].servo.commanded_ft_s) == pytest.approx(
        0.3 * T_world_tcp[:3, 2], abs=1e-12
    )


@pytest.mark.parametrize("how", ["let go", "lapsed"])
def test_letting_go_or_a_lapsed_command_stops_within_the_deceleration(
    ik: TableIK, how: str
) -> None:
    controller = at(ik, (20.0, 0.0, 10.0))
    speed = 0.75
    hold(controller, (speed, 0.0, 0.0), 100)
    before = controller.state.tcp_commanded_ft.copy()
    if how == "let go":
        controller.servo((0.0, 0.0, 0.0))
    # No more commands: within the dead-man's time and the deceleration, the arm rests.
    a = SETTINGS.servo_acceleration_ft_s2
    lapse = 0.0 if how == "let go" else SETTINGS.servo_timeout_s
    limit_ft = speed * (lapse + 2 * DT) + speed * speed / (2 * a)
    ticks = math.ceil((lapse + speed / a) / DT) + 3
    states = [controller.run_ticks(1) for _ in range(ticks)]
    assert states[-1].servo.ended is not None
    assert ("let go" if how == "let go" else "dead-man") in states[-1].servo.ended
    assert states[-1].at_rest or not np.any(states[-1].dq_commanded)
    moved = float(np.linalg.norm(states[-1].tcp_commanded_ft - before))
    assert 0.5 * limit_ft < moved <= limit_ft
    # And it slowed at the servo's deceleration, no faster (no jolt).
    tcp = np.array([before] + [s.tcp_commanded_ft for s in states])
    v = np.linalg.norm(np.diff(tcp, axis=0), axis=-1) / DT
    assert np.max(-np.diff(v)) / DT <= a * (1 + 1e-6)


def test_a_stale_stream_stops_even_while_the_jog_is_fast(ik: TableIK) -> None:
    controller = at(ik, (20.0, 0.0, 10.0))
    hold(controller, (0.6, 0.0, 0.0), 60)
    state = controller.run_for(SETTINGS.servo_timeout_s + 1.0)
    assert not np.any(state.dq_commanded)
    assert "dead-man" in state.servo.ended


@pytest.mark.parametrize(
    ("start", "velocity", "word"),
    [
        ((30.0, 0.0, 10.0), (0.75, 0.0, 0.0), "wall"),
        ((26.0, 0.0, 6.0), (0.0, 0.0, -0.5), "floor"),
        ((20.0, 0.0, 20.0), (-0.5, 0.0, 0.0), "edge of the table"),
    ],
)
def test_jogging_into_the_tank_or_the_tables_edge_stops_there_with_the_reason(
    ik: TableIK, start: tuple[float, float, float], velocity: tuple[float, float, float], word: str
) -> None:
    controller = at(ik, start)
    states = hold(controller, velocity, 1500, until_held_at_rest=True)
    last = states[-1]
    assert not np.any(last.dq_commanded), "held at the edge, not creeping"
    assert word in (last.servo.held or "")
    legal = MODEL.arm.tank_clearance_ft
    clearances = [s.tank_clearance_ft for s in states]
    assert min(clearances) >= legal - 1e-9
    if word != "edge of the table":
        assert last.tank_clearance_ft < legal + 0.1  # at the legal clearance, not short of it
    # It slowed down into it, never a jump to rest: its last moving ticks crawl in.
    tcp = np.array([s.tcp_commanded_ft for s in states])
    v = np.linalg.norm(np.diff(tcp, axis=0), axis=-1) / DT
    moving = v[v > 1e-9]
    assert moving[:20].max() > 0.3 and (moving[-5:] < 0.1).all()


PIPE = Cylinder("pipe", (24.0, 0.0, 9.0), (24.0, 0.0, 17.0), 0.3)


@pytest.fixture(scope="module")
def pipe_ik() -> tuple[Model, TableIK]:
    model = Model(tank=TankConfig(obstacles=(PIPE,)))
    grid = volume_grid((20.0, 26.0), (-2.0, 2.0), (11.0, 15.0), 2.0, model=model, name="pipe")
    return model, TableIK(model, train(model, grid, seed=0))


def test_jogging_into_an_object_stops_at_its_legal_clearance(
    pipe_ik: tuple[Model, TableIK],
) -> None:
    model, ik = pipe_ik
    controller = at(ik, (21.0, 0.0, 13.0), model)
    states = hold(controller, (0.5, 0.0, 0.0), 600, until_held_at_rest=True)
    last = states[-1]
    assert not np.any(last.dq_commanded)
    assert "pipe" in (last.servo.held or "")
    legal = model.arm.tank_clearance_ft
    near = clearance(model, np.array([s.q_commanded for s in states])).tank_ft
    assert near.min() >= legal - 1e-9
    assert float(near[-1]) < legal + 0.1
    assert last.tcp_commanded_ft[0] < 24.0 - 0.3 - legal


def test_a_seam_is_refused_not_crossed(ik: TableIK) -> None:
    # Down the plane at x 20 ft the table switches from curls to hooks at z 1.77 ft.
    controller = at(ik, (20.0, 0.0, 5.0))
    states = hold(controller, (0.0, 0.0, -0.5), 800, until_held_at_rest=True)
    last = states[-1]
    assert "seam" in (last.servo.held or "")
    assert not np.any(last.dq_commanded)
    assert last.tcp_commanded_ft[2] > 1.77
    q = np.array([s.q11_commanded for s in states])
    # The arm kept its shape: no joint turned more than a tick at its velocity limit.
    assert (np.abs(np.diff(q, axis=0)) <= MODEL.independent_velocity_limits * DT * (1 + 1e-9)).all()


def test_no_joint_step_above_the_limiters_bound_along_1000_random_jogs(ik: TableIK) -> None:
    rng = np.random.default_rng(7)
    controller = at(ik, (24.0, 0.0, 12.0))
    v_max = MODEL.independent_velocity_limits
    a_max = MODEL.independent_acceleration_limits
    lower, upper = MODEL.independent_lower, MODEL.independent_upper
    previous = controller.state
    frames = ("tank", "cylindrical", "tool")
    v_before = np.zeros(len(v_max))
    ticks = 0
    for _ in range(1000):
        velocity = rng.normal(size=3)
        velocity *= rng.uniform(0.05, 1.0) / np.linalg.norm(velocity)
        frame = frames[int(rng.integers(3))]
        gripper = float(rng.choice([0.0, 0.3, -0.3]))
        for _ in range(int(rng.integers(1, 5))):
            if rng.random() < 0.9:
                controller.servo(velocity, frame=frame, gripper_rad_s=gripper)
            state = controller.run_ticks(1)
            ticks += 1
            v = (np.asarray(state.q11_commanded) - np.asarray(previous.q11_commanded)) / DT
            assert (np.abs(v) <= v_max * (1 + 1e-9)).all()
            assert (np.abs(v - v_before) <= a_max * DT * (1 + 1e-6) + 1e-12).all()
            v_before = v
            assert (state.q11_commanded >= lower - 1e-12).all()
            assert (state.q11_commanded <= upper + 1e-12).all()
            assert state.tank_clearance_ft >= MODEL.arm.tank_clearance_ft - 1e-9
            assert state.self_clearance_ft >= MODEL.arm.self_clearance_ft - 1e-9
            previous = state
    assert ticks > 2000


def test_a_servo_command_needs_robotic_mode_control_an_ik_and_finite_numbers(
    ik: TableIK,
) -> None:
    controller = Controller(MODEL, ik, clock=FakeClock())
    with pytest.raises(ModeError, match="robotic"):
        controller.servo((0.1, 0.0, 0.0))
    controller.set_mode("robotic")
    for bad, match in [
        ((0.1, float("nan"), 0.0), "NaN"),
        ((0.1, 0.0), "3 numbers"),
        ("fast", "3 numbers"),
    ]:
        with pytest.raises(CommandError, match=match):
            controller.servo(bad)
    with pytest.raises(CommandError, match="frame must be one of tank, tool, cylindrical"):
        controller.servo((0.1, 0.0, 0.0), frame="world")
    assert controller.claim_operator("page-1")
    with pytest.raises(ControlHeldError):
        controller.servo((0.1, 0.0, 0.0))
    controller.servo((0.1, 0.0, 0.0), client_id="page-1")
    state = controller.run_ticks(5)
    assert state.servo is not None and state.servo.active
    no_ik = Controller(MODEL, None, clock=FakeClock())
    no_ik.set_mode("robotic")
    with pytest.raises(ModeError, match="IK table"):
        no_ik.servo((0.1, 0.0, 0.0))


def test_a_jog_is_one_record_from_its_start_to_its_end(ik: TableIK) -> None:
    controller = at(ik, (20.0, 0.0, 10.0))
    hold(controller, (0.5, 0.0, 0.0), 50)
    hold(controller, (0.0, 0.0, 0.5), 50)
    controller.servo((0.0, 0.0, 0.0))
    state = controller.run_for(2.0)
    jog = state.servo
    assert jog.jog == 1 and jog.ended == "let go" and jog.messages == 101
    assert jog.start_ft == pytest.approx([20.0, 0.0, 10.0], abs=1e-9)
    assert jog.tcp_ft == pytest.approx(state.tcp_commanded_ft, abs=1e-9)
    assert jog.travelled_ft > float(np.linalg.norm(jog.tcp_ft - jog.start_ft))
    assert jog.ended_s is not None and jog.ended_s > jog.started_s
    hold(controller, (0.0, 0.3, 0.0), 10)
    assert controller.state.servo.jog == 2


def test_a_jog_replaces_a_target_and_a_target_or_a_stop_ends_a_jog(ik: TableIK) -> None:
    controller = at(ik, (20.0, 0.0, 10.0))
    controller.set_target([26.0, 0.0, 14.0])
    controller.run_ticks(50)
    assert controller.state.path_ft is not None
    states = hold(controller, (0.0, 0.0, 0.3), 5)
    assert states[-1].path_ft is None and states[-1].target_ft is None
    assert states[-1].servo.active
    # The jog starts from the arm's motion, without a jump.
    q = np.array([s.q11_commanded for s in states])
    assert (np.abs(np.diff(q, axis=0)) <= MODEL.independent_velocity_limits * DT * (1 + 1e-9)).all()
    controller.set_target([22.0, 0.0, 12.0])
    assert controller.state.servo.ended is None  # ended on the next published state
    assert controller.run_ticks(1).servo.ended == "replaced by a new target"
    hold(controller, (0.0, 0.0, 0.3), 5)
    controller.estop("test")
    state = controller.run_ticks(1)
    assert state.servo.ended is not None and "e-stop" in state.servo.ended
    with pytest.raises(ModeError):
        controller.servo((0.0, 0.0, 0.3))


def test_a_start_off_the_tables_answer_is_blended_out_with_the_tcp_on_its_line(
    ik: TableIK,
) -> None:
    answer = ik.solve(np.array([22.0, 0.0, 12.0]))
    q = np.array(answer.q)
    # Another arm shape for about the same TCP: the wrist turned a little (teleop).
    q[16] += math.radians(4.0)
    controller = Controller(MODEL, ik, clock=FakeClock(), initial_q=q)
    controller.set_mode("robotic")
    p0 = controller.run_ticks(1).tcp_commanded_ft.copy()
    states = hold(controller, (0.3, 0.0, 0.0), 600)
    tcp = np.array([s.tcp_commanded_ft for s in states])
    travelled = float(np.linalg.norm(tcp[-1] - p0))
    assert travelled > 2.0
    assert (
        line_error_ft(tcp, p0, np.array([1.0, 0.0, 0.0])).max() * 12 <= LINE_IN_PER_FT * travelled
    )
    # Past the blend the arm is on the table's own answer.
    own = ik.solve(np.array(tcp[-1]))
    positioning = list(FIRST_JOINT_OF_INDEPENDENT[:N_POSITIONING])
    assert np.asarray(states[-1].q11_commanded)[:N_POSITIONING] == pytest.approx(
        np.asarray(own.q)[positioning], abs=1e-6
    )


def test_the_slacks_prefetch_changes_nothing_but_when(ik: TableIK) -> None:
    """The real loop computes the next tick's request in the slack after each tick
    (`Controller.after_step`); the ticks must be bit for bit those computed in the tick."""
    rng = np.random.default_rng(11)
    commands = []
    for _ in range(40):
        velocity = rng.normal(size=3) * 0.3
        frame = ("tank", "cylindrical", "tool")[int(rng.integers(3))]
        commands += [(velocity, frame)] * int(rng.integers(1, 12))
        if rng.random() < 0.3:
            commands += [None] * int(rng.integers(1, 15))  # let go, or a lapse
    runs = []
    for prefetch in (False, True):
        controller = at(ik, (24.0, 0.0, 12.0))
        states = []
        for command in commands:
            if command is not None:
                controller.servo(command[0], frame=command[1])
            controller.clock.sleep_until(controller.state.time_s + DT)
            states.append(controller.step())
            if prefetch:
                controller.after_step()
        runs.append(states)
    for plain, fetched in zip(*runs, strict=True):
        assert np.array_equal(plain.q11_commanded, fetched.q11_commanded)
        assert np.array_equal(plain.dq_commanded, fetched.dq_commanded)
        assert plain.limits == fetched.limits
        assert (plain.servo is None) == (fetched.servo is None)
        if plain.servo is not None:
            assert plain.servo.held == fetched.servo.held
            assert plain.servo.ended == fetched.servo.ended
