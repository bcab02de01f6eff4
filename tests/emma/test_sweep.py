"""The sweep over the waste: a raster at a standoff that follows the surface, covers its
region and is served by the table IK everywhere."""

from __future__ import annotations

import numpy as np
import pytest

from emma.errors import ConfigurationError
from emma.grid import volume_grid
from emma.ik import TableIK
from emma.model import Model, TankConfig, WasteSurface
from emma.sweep import plan_sweep, surface_height
from emma.trainer import train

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
    assert plan.duration_s == pytest.approx(plan.length_ft / 0.75)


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
