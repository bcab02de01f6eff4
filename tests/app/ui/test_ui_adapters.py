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
