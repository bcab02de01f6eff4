"""Planning apart from the controller (`emma.motion.planning`): the same plans wherever they are
made, pickled with the table IK named (not copied), "at rest" never while a target is
planned, and the nearest point offered for an unreachable target the nearest."""

from __future__ import annotations

import pickle
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from emma.arm.model import default_model
from emma.control.clock import FakeClock
from emma.control.controller import Controller, OutOfWorkspaceError
from emma.ik.table_ik import TableIK, UnsharedIKError
from emma.motion.follower import PathFollower
from emma.motion.planning import Speeds, follow_target
from emma.tables.table import load_table
from emma.training.reachability import nearest_legal

MODEL = default_model()
COMMITTED = Path(__file__).resolve().parents[3] / "tables"


@pytest.fixture(scope="module")
def ik() -> TableIK:
    return TableIK(MODEL, load_table(COMMITTED / "default.npz", MODEL)).share()


def _robotic(ik: TableIK, **options: object) -> Controller:
    controller = Controller(MODEL, ik, clock=FakeClock(), **options)  # type: ignore[arg-type]
    controller.set_mode("robotic")
    return controller


def test_a_plan_pickles_with_its_ik_named_and_follows_the_same(ik: TableIK) -> None:
    controller = _robotic(ik)
    tcp = np.asarray(controller.state.tcp_commanded_ft)
    target = tcp + np.array([1.0, 0.0, -0.5])
    q11, dq11 = controller._q11.copy(), controller._dq11.copy()
    plan = follow_target(ik, controller._limiter, MODEL, target, q11, dq11, Speeds(0.75, 0.5))
    data = pickle.dumps(plan)
    assert len(data) < 200_000  # the table IK is not in it
    again = pickle.loads(data)
    assert again.follower.path.ik is ik
    s = np.linspace(0.0, plan.follower.length_ft, 25)
    assert np.array_equal(again.follower.path.q_at(s), plan.follower.path.q_at(s))
    # A process that holds no IK of that table says so (the table changed meanwhile).
    with pytest.raises(UnsharedIKError, match="does not hold"):
        pickle.loads(data.replace(ik.share_key.encode(), b"0" * len(ik.share_key)))


def test_a_target_being_planned_is_not_at_rest(ik: TableIK) -> None:
    release = threading.Event()

    def slow(*args: object, **kwargs: object) -> PathFollower:
        release.wait(10.0)
        return PathFollower.plan(*args, **kwargs)  # type: ignore[arg-type]

    controller = _robotic(ik, planner=slow)
    assert controller.step().at_rest
    tcp = np.asarray(controller.state.tcp_commanded_ft)
    goal = tcp + np.array([1.0, 0.0, 0.0])
    sent = threading.Thread(target=controller.set_target, args=(goal,))
    sent.start()
    deadline = time.monotonic() + 10.0
    while controller.step().planning is None:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    state = controller.step()
    assert not state.at_rest and "target" in str(state.planning)
    assert state.path_ft is None  # not moving yet: only about to
    release.set()
    sent.join(10.0)
    state = controller.step()
    assert state.planning is None and state.path_ft is not None and not state.at_rest


def test_the_nearest_point_offered_is_the_nearest(ik: TableIK) -> None:
    """The README's example: (3, 0, 20) ft, by the mast, out of reach."""
    controller = _robotic(ik)
    target = np.array([3.0, 0.0, 20.0])
    with pytest.raises(OutOfWorkspaceError) as refused:
        controller.set_target(target)
    offered = refused.value.nearest_ft
    best = nearest_legal(MODEL, target[None], starts=32, stop_when_exact=False)
    gap_in = (np.linalg.norm(offered - target) - best.distance_ft[0]) * 12.0
    assert gap_in <= 0.1, f"the offered point is {gap_in:.2f} in farther than the nearest"
    assert bool(ik.solve(offered[None]).ok[0])  # and the IK answers it: a target to take
