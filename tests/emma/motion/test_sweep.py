"""The sweep over the waste: a raster at a standoff that follows the surface, covers its
region and is served by the table IK everywhere."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from emma.arm.model import Model
from emma.arm.tank import TankConfig, WasteSurface
from emma.control.controller import CommandError, Controller, ControllerState, ModeError
from emma.errors import ConfigurationError, NonFiniteError
from emma.ik.table_ik import TableIK
from emma.motion.sweep import (
    GRIPPER_RAMP_FT,
    JUMP_DEG_PER_FT,
    gripper_down,
    plan_sweep,
    surface_height,
)
from emma.tables.grid import volume_grid
from emma.training.profiles import gripper_from_down_rad
from emma.training.trainer import train

REGION = (22.0, 26.0, -2.0, 2.0)


@pytest.fixture(scope="module")
def sloped() -> TableIK:
    """A sloped, wavy waste surface and a small 3-D table over it."""
    axis = np.arange(-38.0, 38.0 + 1e-9, 2.0)
    X, Y = np.meshgrid(axis, axis)
    waste = WasteSurface((-38.0, -38.0), 2.0, 2.5 + 0.05 * X + 0.3 * np.sin(Y / 3.0))
    model = Model(tank=TankConfig(waste=waste))
    grid = volume_grid((20.0, 28.0), (-4.0, 4.0), (3.0, 9.0), 2.0, model=model, name="sweep")
    return TableIK(model, train(model, grid, seed=0))


def test_the_sweep_covers_its_region_at_its_standoff(sloped: TableIK) -> None:
    plan = plan_sweep(sloped, REGION, spacing_ft=0.5, standoff_ft=2.0)
    assert plan.lines == 8 and plan.coverage >= 0.99 and plan.skipped_ft == 0.0
    # Along the whole path (densely, between its points too) the TCP keeps the standoff
    # within 0.5 in: the points sit at every change of the surface's slope.
    p = plan.points_ft
    t = np.linspace(0.0, 1.0, 40)[None, :, None]
    dense = (p[:-1, None] + t * (p[1:] - p[:-1])[:, None]).reshape(-1, 3)
    waste = sloped.model.tank.waste
    standoff = dense[:, 2] - surface_height(waste, dense[:, 0], dense[:, 1])
    assert np.abs(standoff - 2.0).max() <= 0.5 / 12.0
    # Every point is served by the table, legally; the lines alternate direction.
    answer = sloped.solve(p)
    assert answer.ok.all() and sloped.model.is_legal(answer.q).all()
    starts = [p[plan.line_of_point == k][[0, -1], 0] for k in range(plan.lines)]
    assert all((s[1] > s[0]) == (k % 2 == 0) for k, s in enumerate(starts))
    # Under the joint limits too: no faster than the TCP speed limit allows.
    assert plan.duration_s >= plan.length_ft / 0.75


def test_a_wider_spacing_makes_fewer_lines_and_still_covers(sloped: TableIK) -> None:
    plan = plan_sweep(sloped, REGION, spacing_ft=1.5, standoff_ft=2.5)
    assert plan.lines == 3 and plan.spacing_ft == pytest.approx(4.0 / 3.0)
    assert plan.coverage >= 0.99


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"region_ft": (26.0, 22.0, -2.0, 2.0)}, "min < max"),
        ({"spacing_ft": 0.0}, "spacing_ft must be"),
        ({"standoff_ft": 0.1}, "standoff_ft must be"),
        ({"region_ft": (-5.0, -1.0, -2.0, 2.0)}, "can be reached"),
        ({"region_ft": (22.0, 60.0, -2.0, 2.0)}, "over the tank's floor"),
        ({"region_ft": (-37.0, 37.0, -37.0, 37.0), "spacing_ft": 0.1}, "at most 50000"),
    ],
)
def test_bad_sweeps_are_refused(sloped: TableIK, kwargs: dict[str, object], message: str) -> None:
    options: dict[str, object] = {"region_ft": REGION, "spacing_ft": 0.5, "standoff_ft": 2.0}
    options.update(kwargs)
    region = options.pop("region_ft")
    with pytest.raises(ConfigurationError, match=message):
        plan_sweep(sloped, region, **options)  # type: ignore[arg-type]


# ------------------------------------------------------------------ running a sweep


def run_sweep(sloped: TableIK) -> tuple[Controller, np.ndarray]:
    from emma.control.clock import FakeClock

    plan = plan_sweep(sloped, REGION, spacing_ft=1.0, standoff_ft=2.0)
    # The small table does not reach home: start where it serves, 2 ft off the raster.
    start = sloped.solve(np.array([[24.0, 1.0, 7.0]])).q[0]
    c = Controller(sloped.model, sloped, clock=FakeClock(), initial_q=start)
    c.set_mode("robotic")
    c.start_sweep(plan.points_ft)
    return c, plan.points_ft


def ticks_until(
    c: Controller, done: Callable[[ControllerState], bool], limit_s: float
) -> list[ControllerState]:
    states = [c.state]
    for _ in range(round(limit_s * c.rate_hz)):
        states.append(c.run_ticks(1))
        if done(states[-1]):
            return states
    raise AssertionError(f"not within {limit_s} s: {states[-1].task}")


def test_a_sweep_runs_its_raster_under_every_limit_keeping_the_standoff(sloped: TableIK) -> None:
    c, points = run_sweep(sloped)
    states = ticks_until(c, lambda s: s.task is not None and s.task.status == "finished", 300.0)
    statuses = [s.task.status for s in states if s.task is not None]
    assert statuses[0] == "approaching" and "running" in statuses and statuses[-1] == "finished"
    task = states[-1].task
    assert task is not None and task.progress_ft == pytest.approx(task.length_ft)
    # Under every limit: joint speeds and accelerations within theirs, the TCP speed too.
    q = np.array([s.q_commanded for s in states])
    v = np.diff(q, axis=0) * c.rate_hz
    assert np.all(np.abs(v) <= np.asarray(c.model.velocity_limits) * (1 + 1e-9) + 1e-12)
    a = np.diff(v, axis=0) * c.rate_hz
    assert np.all(np.abs(a) <= np.asarray(c.model.acceleration_limits) * (1 + 1e-6) + 1e-9)
    running = [s for s in states if s.task is not None and s.task.status == "running"]
    tcp = np.array([s.tcp_commanded_ft for s in running])
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) * c.rate_hz
    assert speed.max() <= c.settings.tcp_speed_ft_s * (1 + 1e-6)
    # The commanded TCP keeps to the raster, so the standoff holds within half an inch.
    dense = (
        points[:-1, None] + np.linspace(0, 1, 50)[None, :, None] * np.diff(points, axis=0)[:, None]
    ).reshape(-1, 3)
    off = np.array([np.min(np.linalg.norm(dense - p, axis=1)) for p in tcp[::5]])
    assert off.max() <= 0.5 / 12.0
    assert min(s.tank_clearance_ft for s in states) >= c.model.arm.tank_clearance_ft
    # The gripper points down where the arm allows: here, everywhere past the first turn.
    q_run = np.array([s.q_commanded for s in running])
    down = np.degrees(gripper_from_down_rad(c.model.chain_points(q_run)))
    assert np.median(down) < 2.0, np.median(down)


def test_the_gripper_turns_down_keeping_the_tcp_exact_legal_and_continuous(
    sloped: TableIK,
) -> None:
    plan = plan_sweep(sloped, REGION, spacing_ft=1.0, standoff_ft=2.0)
    points = plan.points_ft
    q = gripper_down(sloped, points)
    model = sloped.model
    assert np.linalg.norm(model.tcp(q) - points, axis=1).max() <= 1e-3 / 12.0
    assert model.is_legal(q).all()
    down = np.degrees(gripper_from_down_rad(model.chain_points(q)))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    assert down[0] == pytest.approx(
        np.degrees(gripper_from_down_rad(model.chain_points(sloped.solve(points[:1]).q)))[0]
    )  # it starts in the table's pose, where the approach ends
    assert np.all(down[s >= GRIPPER_RAMP_FT] < 1.0)
    assert plan.gripper_down_deg[0] < 1.0  # the plan says what the run will do
    steps = np.degrees(np.abs(np.diff(q, axis=0)).max(axis=1)) / np.diff(s)
    assert steps.max() <= JUMP_DEG_PER_FT


def test_a_sweep_pauses_on_its_path_resumes_and_cancels(sloped: TableIK) -> None:
    c, _ = run_sweep(sloped)
    ticks_until(c, lambda s: s.task is not None and s.task.status == "running", 120.0)
    c.run_for(2.0)
    c.pause_task()
    states = ticks_until(c, lambda s: s.task.status == "paused" and s.at_rest, 20.0)  # type: ignore[union-attr]
    assert "pausing" in [s.task.status for s in states]  # type: ignore[union-attr]
    held = states[-1]
    c.run_for(6.0)  # longer than the follower's stall time: a pause is not a stall
    assert c.state.task.status == "paused" and c.state.at_rest  # type: ignore[union-attr]
    assert c.state.task.progress_ft == held.task.progress_ft  # type: ignore[union-attr]
    c.resume_task()
    ticks_until(c, lambda s: s.task.progress_ft > held.task.progress_ft + 0.5, 20.0)  # type: ignore[union-attr]
    c.cancel_task()
    states = ticks_until(c, lambda s: not s.task.active, 20.0)  # type: ignore[union-attr]
    end = states[-1]
    assert end.task.note == "cancelled" and end.mode == "robotic"  # type: ignore[union-attr]
    c.run_for(1.0)
    assert c.state.at_rest and c.state.path_ft is None
    with pytest.raises(ModeError, match="no task is running"):
        c.resume_task()


def test_an_estop_ends_a_sweep_and_it_cannot_be_resumed(sloped: TableIK) -> None:
    c, _ = run_sweep(sloped)
    ticks_until(c, lambda s: s.task is not None and s.task.status == "running", 120.0)
    c.estop("test")
    c.run_for(0.1)
    task = c.state.task
    assert task is not None and task.status == "ended" and "e-stop (test)" in str(task.note)
    with pytest.raises(ModeError):
        c.resume_task()


def test_a_sweep_the_table_cannot_serve_is_refused_and_nothing_moves(sloped: TableIK) -> None:
    from emma.control.clock import FakeClock

    start = sloped.solve(np.array([[24.0, 1.0, 7.0]])).q[0]
    c = Controller(sloped.model, sloped, clock=FakeClock(), initial_q=start)
    with pytest.raises(ModeError, match="robotic"):
        c.start_sweep([[24.0, 0.0, 5.0], [25.0, 0.0, 5.0]])
    c.set_mode("robotic")
    far = [[24.0, 0.0, 5.0], [39.0, 0.0, 5.0]]  # beyond the tank's wall
    with pytest.raises(CommandError, match="refused"):
        c.start_sweep(far)
    with pytest.raises(CommandError, match="2 or more points"):
        c.start_sweep([[24.0, 0.0, 5.0]])
    with pytest.raises(NonFiniteError):
        c.start_sweep([[24.0, 0.0, 5.0], [float("nan"), 0.0, 5.0]])
    c.run_for(0.5)
    assert c.state.at_rest and c.state.task is None
