import numpy as np

from app.scene import palette as _palette
from app.ui._scene import node_colors


def test_ramp_maps_ends_and_clips():
    colors = _palette.ramp_colors(np.array([-1.0, 0.0, 0.5, 1.0, 2.0]), low=0.0, high=1.0)
    assert colors.dtype == np.uint8
    assert colors.shape == (5, 3)
    np.testing.assert_array_equal(colors[0], colors[1])
    np.testing.assert_array_equal(colors[3], colors[4])
    np.testing.assert_array_equal(colors[1], (68, 1, 84))
    np.testing.assert_array_equal(colors[3], (253, 231, 37))
    np.testing.assert_array_equal(colors[2], (33, 145, 140))


def test_ramp_gives_non_finite_values_the_high_colour():
    colors = _palette.ramp_colors(np.array([np.nan, np.inf]), low=0.0, high=1.0)
    np.testing.assert_array_equal(colors, [(253, 231, 37)] * 2)


def test_ramp_with_empty_span_is_the_low_colour():
    colors = _palette.ramp_colors(np.array([3.0, 4.0]), low=3.0, high=3.0)
    np.testing.assert_array_equal(colors, [(68, 1, 84)] * 2)


def test_error_colouring_saturates_at_a_tenth_of_a_foot():
    colors = node_colors(np.array([0.0, 0.1, 5.0]), "error")
    np.testing.assert_array_equal(colors[1], colors[2])
    assert not np.array_equal(colors[0], colors[1])


def test_penalty_colouring_ignores_outliers_above_the_95th_percentile():
    values = np.concatenate([np.linspace(0.0, 1.0, 99), [1000.0]])
    colors = node_colors(values, "penalty")
    # Without the percentile, 1.0 would sit near the bottom of the ramp.
    np.testing.assert_array_equal(colors[98], (253, 231, 37))


def test_every_link_has_a_stage_colour_and_shading_stays_in_range():
    assert len(_palette.link_colors()) == 12
    assert _palette.shade((200, 100, 0), 0.5) == (100, 50, 0)
    assert _palette.shade((200, 100, 0), 2.0) == (255, 255, 255)
