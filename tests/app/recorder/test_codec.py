"""A recorded state reads back as the very state published: every field, bit for bit."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from app.recorder.codec import state_from_json, state_json
from emma import default_model
from emma.control.clock import FakeClock
from emma.control.controller import Controller
from emma.control.state import ControllerState
from emma.ik.table_ik import TableIK
from emma.tables.table import load_table

REPO = Path(__file__).resolve().parents[3]


def assert_same(a: ControllerState, b: ControllerState) -> None:
    for f in dataclasses.fields(ControllerState):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert isinstance(y, np.ndarray) and x.dtype == y.dtype, f.name
            assert np.array_equal(x, y, equal_nan=True), f.name
        elif dataclasses.is_dataclass(x):
            assert repr(x) == repr(y), f.name
        elif isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), f.name
        else:
            assert x == y and type(x) is type(y), f.name


def _states() -> list[ControllerState]:
    model = default_model()
    ik = TableIK(model, load_table(REPO / "tables" / "default.npz", model))
    controller = Controller(model, ik, clock=FakeClock())
    states = [controller.run_ticks(2)]
    controller.set_mode("teleop")
    targets = controller.state.q11_commanded.copy()
    targets[0] += math.radians(3.0)
    controller.set_joint_targets(targets)
    states.append(controller.run_ticks(10))
    controller.set_mode("robotic")
    tcp = np.asarray(controller.state.tcp_commanded_ft)
    controller.set_target(tcp + np.array([0.0, 0.0, -1.0]))
    states.append(controller.run_ticks(5))  # a path, a target, the task-free robotic mode
    controller.estop("a test stop")
    states.append(controller.run_ticks(1))
    return states


def test_every_field_of_published_states_reads_back_bit_for_bit() -> None:
    states = _states()
    assert states[2].path_ft is not None and states[3].estopped and states[3].drive is not None
    for state in states:
        text = state_json(state)
        assert "\n" not in text
        assert_same(state, state_from_json(text))


def test_a_nan_field_is_null_in_the_json_and_nan_again() -> None:
    state = dataclasses.replace(_states()[0], tank_clearance_ft=math.nan)
    text = state_json(state)
    assert '"tank_clearance_ft":null' in text
    assert_same(state, state_from_json(text))


@pytest.mark.parametrize(
    ("text", "words"),
    [("not json", "not a recorded state"), ("[1, 2]", "must be an object"), ("{}", "has no")],
)
def test_what_is_not_a_recorded_state_is_refused_saying_so(text: str, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        state_from_json(text)
