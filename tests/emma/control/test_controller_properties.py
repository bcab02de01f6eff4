"""Property tests: whatever the command stream, no limit is ever exceeded.

Random streams of modes, joint targets (inside and outside the limits), jogs, robotic
targets, e-stops and resets, NaN commands, speed scales and silent gaps drive a controller
under a FakeClock; every tick is checked: positions inside the limits, velocities and
accelerations within theirs (commanded and measured), the coupling, clearance >= 0.
"""

from __future__ import annotations

import numpy as np
from _controller_tables import coarse_ik
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emma import EmmaError, NonFiniteError, default_model
from emma.control.clock import FakeClock
from emma.control.controller import MODES, Controller, ControllerState

MODEL = default_model()
LOWER, UPPER = np.asarray(MODEL.lower), np.asarray(MODEL.upper)
V20 = np.asarray(MODEL.velocity_limits)
A20 = np.asarray(MODEL.acceleration_limits)
LOWER11 = np.asarray(MODEL.independent_lower)
UPPER11 = np.asarray(MODEL.independent_upper)
V11 = np.asarray(MODEL.independent_velocity_limits)

fractions = st.lists(st.floats(-0.2, 1.2), min_size=11, max_size=11)
motion = st.one_of(
    st.tuples(st.just("targets"), fractions),
    st.tuples(st.just("jog stream"), st.lists(st.floats(-1.5, 1.5), min_size=11, max_size=11)),
)
actions = st.one_of(
    motion,
    motion,
    motion,
    st.tuples(st.just("ticks"), st.integers(1, 25)),
    st.tuples(st.just("mode"), st.sampled_from(MODES)),
    st.tuples(st.just("jog"), st.lists(st.floats(-1.5, 1.5), min_size=11, max_size=11)),
    st.tuples(st.just("nan"), st.sampled_from(["targets", "jog", "target", "scale"])),
    st.tuples(st.just("estop"), st.none()),
    st.tuples(st.just("reset"), st.none()),
    st.tuples(st.just("gap"), st.floats(0.05, 1.2)),
    st.tuples(st.just("scale"), st.floats(0.05, 1.0)),
)


def _near_the_tank(n: int = 64) -> np.ndarray:
    """Legal starts (n, 20) within 1.5 ft of the legal tank clearance: walls, floor, dome."""
    rng = np.random.default_rng(7)
    q = MODEL.expand(rng.uniform(LOWER11, UPPER11, (20000, 11)))
    c = MODEL.clearance(q)
    near = MODEL.is_legal(q) & (c.tank_ft < MODEL.arm.tank_clearance_ft + 1.5)
    return q[near][:n]


STARTS = _near_the_tank()


def check_ticks(states: list[ControllerState], dt: float) -> None:
    for field in ("q_commanded", "q_measured"):
        q = np.array([getattr(s, field) for s in states])
        assert np.all(q >= LOWER - 1e-12) and np.all(q <= UPPER + 1e-12), field
        v = np.diff(q, axis=0) / dt
        assert np.all(np.abs(v) <= V20 * (1 + 1e-9) + 1e-12), field
        a = np.diff(v, axis=0) / dt
        assert np.all(np.abs(a) <= A20 * (1 + 1e-6) + 1e-9), field
        coupled = MODEL.expand(MODEL.reduce(q, atol=1e-12))
        np.testing.assert_allclose(q, coupled, atol=1e-12)
    for s in states:
        assert s.tank_clearance_ft >= 0.0 and s.self_clearance_ft >= 0.0
    commanded = MODEL.clearance(np.array([s.q_commanded for s in states]))
    assert np.all(commanded.tank_ft >= 0.0) and np.all(commanded.self_ft >= 0.0)


def pending(c: Controller) -> tuple[object, ...]:
    """What the controller has been told to do (to see that a rejected command left it)."""
    target = None if c._target_ft is None else tuple(c._target_ft)
    jog = None if c._jog is None else tuple(c._jog)
    return (c._mode, tuple(c._joint_targets), jog, target, c._speed_scale)


def execute(c: Controller, clock: FakeClock, action: tuple[str, object]) -> list[ControllerState]:
    kind, value = action
    try:
        if kind == "ticks":
            return [c.run_ticks(1) for _ in range(int(value))]  # type: ignore[call-overload]
        if kind == "jog stream":
            states = []
            for _ in range(150):  # 3 s of fresh updates: long enough to reach a limit
                c.jog(np.asarray(value) * V11)
                states.append(c.run_ticks(1))
            return states
        if kind == "gap":
            return [c.run_ticks(1) for _ in range(round(float(value) * c.rate_hz))]  # type: ignore[arg-type]
        if kind == "mode":
            c.set_mode(str(value))
        elif kind == "targets":
            c.set_joint_targets(LOWER11 + np.asarray(value) * (UPPER11 - LOWER11))
        elif kind == "jog":
            c.jog(np.asarray(value) * V11)
        elif kind == "estop":
            c.estop("test")
        elif kind == "reset":
            c.reset()
        elif kind == "target":
            r, z, phi = value  # type: ignore[misc]
            c.set_target([r * np.cos(phi), r * np.sin(phi), z])
        elif kind == "scale":
            c.set_speed_scale(float(value))  # type: ignore[arg-type]
        elif kind == "nan":
            before = pending(c)
            rejected = False
            try:
                if value == "targets":
                    c.set_joint_targets(np.full(11, np.nan))
                elif value == "jog":
                    c.jog({"stage1_pitch": np.inf})
                elif value == "target":
                    c.set_target([np.nan, 0.0, 10.0])
                else:
                    c.set_speed_scale(float("nan"))
            except (NonFiniteError, EmmaError):
                rejected = True
            assert rejected
            assert pending(c) == before
    except EmmaError:
        pass  # refused commands (wrong mode, latched stop, still stopping) are fine
    return [c.run_ticks(1)]


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(
    st.integers(-1, len(STARTS) - 1),
    fractions,
    st.lists(st.tuples(actions, st.integers(0, 40)), min_size=4, max_size=14),
)
def test_random_streams_in_teleop_and_stops_never_exceed_a_limit(
    start: int, first: list[float], stream: list[tuple[tuple[str, object], int]]
) -> None:
    clock = FakeClock()
    initial = None if start < 0 else STARTS[start]
    c = Controller(MODEL, None, clock=clock, initial_q=initial)
    c.set_mode("teleop")
    c.set_joint_targets(LOWER11 + np.asarray(first) * (UPPER11 - LOWER11))
    states = [c.state]
    for action, ticks in stream:
        states += execute(c, clock, action)
        states += [c.run_ticks(1) for _ in range(ticks)]
    states += [c.run_ticks(1) for _ in range(10)]
    check_ticks(states, c.dt)


# Mostly in the coarse table's reached cells, sometimes anywhere (refused: no motion).
inside = st.tuples(st.floats(19.0, 35.0), st.floats(2.0, 18.0), st.floats(-np.pi, np.pi))
anywhere = st.tuples(st.floats(5.0, 40.0), st.floats(-1.0, 35.0), st.floats(-np.pi, np.pi))
robotic_actions = st.one_of(
    st.tuples(st.just("target"), inside),
    st.tuples(st.just("target"), inside),
    st.tuples(st.just("target"), anywhere),
    st.tuples(st.just("mode"), st.sampled_from(MODES)),
    st.tuples(st.just("targets"), fractions),
    st.tuples(st.just("nan"), st.sampled_from(["targets", "target"])),
    st.tuples(st.just("estop"), st.none()),
    st.tuples(st.just("reset"), st.none()),
    st.tuples(st.just("scale"), st.floats(0.05, 1.0)),
)


@settings(
    max_examples=10,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(st.lists(st.tuples(robotic_actions, st.integers(0, 150)), min_size=3, max_size=8))
def test_random_streams_in_robotic_mode_never_exceed_a_limit(
    stream: list[tuple[tuple[str, object], int]],
) -> None:
    clock = FakeClock()
    c = Controller(MODEL, coarse_ik(), clock=clock)
    c.set_mode("robotic")
    states = [c.state]
    for action, ticks in stream:
        states += execute(c, clock, action)
        states += [c.run_ticks(1) for _ in range(ticks)]
    states += [c.run_ticks(1) for _ in range(10)]
    check_ticks(states, c.dt)
