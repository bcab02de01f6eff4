"""Colours of the scene: one per arm stage, the warning colour, and scalar colour maps.

Colours are RGB tuples of ints 0-255 (what viser takes); arrays are `(N, 3)` uint8.
"""

from __future__ import annotations

import numpy as np

from emma.arm.spec import N_LINKS

Rgb = tuple[int, int, int]

MAST: Rgb = (150, 156, 166)
STAGES_1_3: Rgb = (70, 130, 220)
STAGE_4: Rgb = (60, 175, 120)
STAGE_5: Rgb = (235, 150, 50)
WRIST: Rgb = (160, 100, 210)
GRIPPER: Rgb = (230, 210, 60)

WARNING: Rgb = (230, 40, 40)
"""The whole arm turns this colour when it is stopped (e-stop, watchdog, fault)."""
LIMITED: Rgb = (245, 190, 0)
"""The whole arm turns this colour while a limit (joint, clearance, speed) is binding."""

GHOST: Rgb = (0, 215, 255)
"""The arm at the target: a vivid cyan, apart from every stage colour and the tank."""
GHOST_SNAPPED: Rgb = (255, 120, 200)
GHOST_PREVIEW: Rgb = (255, 150, 0)
"""The arm at a previewed target or joint move that waits for Go: orange."""
COMMANDED: Rgb = (150, 150, 255)
"""The commanded arm, drawn when the drives' measured angles are away from it."""
PATH: Rgb = (235, 0, 170)
"""The planned path: magenta, a hue no stage, node, gizmo axis or tank part uses."""
UNREACHED: Rgb = (220, 30, 30)
TANK_WALL: Rgb = (170, 180, 190)
TANK_FLOOR: Rgb = (120, 110, 95)
DOME_OUTLINE: Rgb = (90, 100, 110)
RISER: Rgb = (110, 115, 120)
CONTENTS: Rgb = (140, 120, 100)
"""Objects in the tank (pipes, circulators, trees): solid, a dull bronze."""
CONTENTS_PREVIEW: Rgb = (230, 170, 60)
"""An object being edited, where Apply would put it (translucent)."""
SWEEP_PREVIEW: Rgb = (255, 255, 255)
"""A planned sweep's raster: white, apart from the nodes' blue-to-yellow ramp, the path's
magenta and the waste's browns."""

STATUS_STOPPED = "#c62828"
"""The panel's status banner (CSS) while the arm is stopped: e-stop, fault, a stop."""
STATUS_LIMITED = "#b26a00"
"""... while a limit binds."""
STATUS_OK = "#2e7d32"
"""... while the arm is free to move in its mode."""

_LINK_STAGE: tuple[Rgb, ...] = (
    MAST,
    STAGES_1_3,
    STAGES_1_3,
    STAGES_1_3,
    STAGE_4,
    STAGE_4,
    STAGE_4,
    STAGE_5,
    STAGE_5,
    STAGE_5,
    WRIST,
    GRIPPER,
)
assert len(_LINK_STAGE) == N_LINKS

# Anchor colours of a perceptual ramp close to viridis: low values dark blue, high yellow.
_RAMP = np.array(
    [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ],
    dtype=float,
)


def link_colors() -> tuple[Rgb, ...]:
    """The colour of each of the 12 links (mast first), by stage."""
    return _LINK_STAGE


def shade(color: Rgb, factor: float) -> Rgb:
    """`color` darkened (factor < 1) or lightened towards white (factor > 1)."""
    c = np.asarray(color, dtype=float)
    out = c * factor if factor <= 1.0 else c + (255.0 - c) * min(factor - 1.0, 1.0)
    r, g, b = (round(float(v)) for v in np.clip(out, 0, 255))
    return (r, g, b)


def ramp_colors(values: np.ndarray, *, low: float, high: float) -> np.ndarray:
    """Map scalars to the ramp: `low` and below -> first colour, `high` and above -> last.

    values: (N,) any finite floats (non-finite ones get the last colour).
    Returns (N, 3) uint8.
    """
    v = np.asarray(values, dtype=float).reshape(-1)
    span = high - low
    t = np.zeros_like(v) if span <= 0 else (v - low) / span
    t = np.where(np.isfinite(t), np.clip(t, 0.0, 1.0), 1.0)
    x = t * (len(_RAMP) - 1)
    i = np.minimum(x.astype(int), len(_RAMP) - 2)
    f = (x - i)[:, None]
    rgb = _RAMP[i] * (1.0 - f) + _RAMP[i + 1] * f
    return np.round(rgb).astype(np.uint8)


def ramp_css() -> str:
    """The nodes' colour ramp as a CSS gradient (for the legend)."""
    stops = ", ".join(f"rgb({int(r)},{int(g)},{int(b)})" for r, g, b in _RAMP)
    return f"linear-gradient(to right, {stops})"
