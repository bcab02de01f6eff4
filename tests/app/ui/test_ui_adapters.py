"""How a controller state reads in the UI (`app.ui._adapters`), without a server."""

from __future__ import annotations

import numpy as np
import pytest

from app.control.port import ControllerHealth
from app.ui._adapters import controller_lost, step_point


def test_step_points_move_along_each_axis() -> None:
    base = np.array([20.0, 0.0, 10.0])
    np.testing.assert_allclose(step_point(base, "z", 0.5), [20.0, 0.0, 10.5])
    np.testing.assert_allclose(step_point(base, "radial", -1.0), [19.0, 0.0, 10.0])
    arc = step_point(base, "around the mast", 1.0)
    assert np.hypot(arc[0], arc[1]) == pytest.approx(20.0)
    assert np.arctan2(arc[1], arc[0]) == pytest.approx(1.0 / 20.0)
    with pytest.raises(ValueError, match="not x, y, z"):
        step_point(base, "w", 1.0)


@pytest.mark.parametrize(
    ("status", "banner"),
    [
        ("running", None),
        ("starting", None),
        ("lost", "the controller hung; it restarts stopped, with the e-stop latched"),
        ("restarting", "the controller hung; it restarts stopped, with the e-stop latched"),
    ],
)
def test_the_banner_names_a_lost_controller_only(status: str, banner: str | None) -> None:
    health = ControllerHealth(status, "process", 123, 1, "the controller hung", 1.0)  # type: ignore[arg-type]
    assert controller_lost(health) == banner


def _state_with(drive: object, *, commanded_offset_deg: float = 0.0) -> object:
    from dataclasses import replace

    from emma import default_model
    from emma.control.clock import FakeClock
    from emma.control.controller import Controller

    state = Controller(default_model(), None, clock=FakeClock(0.0)).run_ticks(1)
    commanded = np.array(state.q_commanded)
    commanded[2] += np.radians(commanded_offset_deg)
    return replace(state, drive=drive, q_commanded=commanded)


def _report(**changes: object) -> object:
    from dataclasses import replace

    from emma.control.state import DriveReport

    base = DriveReport(
        kind="opcua", link=None, round_trip_s=0.0032, enabled=True, brakes=False, counter=9,
        clock_s=1.0, faults=(), stopped_why="", following_error_rad=np.zeros(20),
    )  # fmt: skip
    return replace(base, **changes)  # type: ignore[arg-type]


def test_the_panel_says_the_drive_link_its_round_trip_and_each_fault() -> None:
    from app.ui._adapters import drive_words

    assert drive_words(_state_with(_report())) == "OPC UA, link up, round trip 3.2 ms"  # type: ignore[arg-type]
    lost = drive_words(_state_with(_report(link="connection refused")))  # type: ignore[arg-type]
    assert lost == "**DRIVE LINK LOST**: connection refused"
    faulted = _report(enabled=False, brakes=True, faults=(("stage2_pitch", "drive fault"),))
    assert drive_words(_state_with(faulted)) == (  # type: ignore[arg-type]
        "OPC UA, link up, round trip 3.2 ms, disabled (brakes on); faults: stage2_pitch: "
        "drive fault"
    )
    quiet_sim = _report(kind="sim", round_trip_s=None)
    assert drive_words(_state_with(quiet_sim)) is None  # type: ignore[arg-type]


def test_the_commanded_arm_is_drawn_only_when_the_measured_one_is_away_from_it() -> None:
    from app.ui._adapters import _scene_inputs

    assert _scene_inputs(_state_with(_report())).q_commanded_ghost is None  # type: ignore[arg-type]
    apart = _scene_inputs(_state_with(_report(), commanded_offset_deg=2.0))  # type: ignore[arg-type]
    assert apart.q_commanded_ghost is not None
