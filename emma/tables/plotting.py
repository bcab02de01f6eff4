"""Pictures of a table: TCP error, neighbour penalty, reached mask, arm configurations.

Matplotlib's object API on the Agg canvas (no pyplot, no global backend), so it is safe in
worker threads and in the web server. Every function draws into a given `Axes`; `figures`
and `render_png` put them together. Plots use feet, inches and degrees.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from emma.tables.table import REASON_LABELS, Reason, Table
from emma.arm.model import default_model
from emma.tables.table import neighbour_step_deg

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from emma.arm.model import Model

PANELS = ("error", "penalty", "reached", "arms")
"""The pictures `emma plot` writes, one PNG each."""

REASON_COLOURS = {
    Reason.REACHED: "#2e7d32",
    Reason.OUTSIDE_TANK: "#ffffff",
    Reason.OUT_OF_REACH: "#9e9e9e",
    Reason.TANK_CLEARANCE: "#ef6c00",
    Reason.SELF_CLEARANCE: "#6a1b9a",
    Reason.JOINT_LIMITS: "#1565c0",
    Reason.PROFILE: "#c62828",
}


def _section(table: Table, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """A 2-D view of per-node values: (horizontal axis, z axis, values `(nz, nh)`, label).

    Plane tables show their plane; volume tables the slice nearest y = 0.
    """
    grid = table.grid
    if grid.kind == "plane":
        return grid.axes[0], grid.axes[1], values.T, "x (radial) ft"
    j = int(np.argmin(np.abs(grid.axes[1])))
    return grid.axes[0], grid.axes[2], values[:, j, :].T, f"x ft (slice y = {grid.axes[1][j]:g} ft)"


def _edges(axis: np.ndarray) -> np.ndarray:
    if axis.size == 1:
        return np.array([axis[0] - 0.5, axis[0] + 0.5])
    middle = 0.5 * (axis[1:] + axis[:-1])
    return np.concatenate([[2 * axis[0] - middle[0]], middle, [2 * axis[-1] - middle[-1]]])


def _map(
    axes: Axes, table: Table, values: np.ndarray, title: str, unit: str, *, log: bool = False
) -> None:
    from matplotlib.colors import LogNorm

    h, z, shown, label = _section(table, values)
    data = np.ma.masked_invalid(np.where(_section(table, table.reached)[2], shown, np.nan))
    norm = None
    if log and data.count():
        positive = data.compressed()[data.compressed() > 0]
        low = float(positive.min()) if positive.size else 1e-6
        norm = LogNorm(vmin=max(low, 1e-6), vmax=max(float(data.max()), low * 10))
        data = np.ma.masked_less_equal(data, 0.0) if positive.size else data
    mesh = axes.pcolormesh(_edges(h), _edges(z), data, cmap="viridis", norm=norm, shading="flat")
    axes.figure.colorbar(mesh, ax=axes, label=unit)
    axes.set_title(title)
    axes.set_xlabel(label)
    axes.set_ylabel("z ft")
    axes.set_aspect("equal")


def draw_error(axes: Axes, table: Table) -> None:
    """TCP error at every reached node (inches, log scale)."""
    error_in = table.error_ft * 12.0
    finite = error_in[table.reached]
    worst = f", max {finite.max():.2g} in" if finite.size else ""
    _map(axes, table, error_in, f"TCP error at nodes{worst}", "inch", log=True)


def draw_penalty(axes: Axes, table: Table) -> None:
    """Largest per-joint difference to a neighbour (degrees, mast excluded)."""
    step = neighbour_step_deg(table.grid, table.q10, table.reached)
    worst = f", max {step[table.reached].max():.1f} deg" if table.reached.any() else ""
    _map(axes, table, step, f"Largest joint step to a neighbour{worst}", "deg")


def draw_reached(axes: Axes, table: Table) -> None:
    """Reached nodes and why the others are not."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    h, z, reason, label = _section(table, table.reason)
    codes = list(Reason)
    cmap = ListedColormap([REASON_COLOURS[r] for r in codes])
    axes.pcolormesh(
        _edges(h), _edges(z), reason, cmap=cmap, vmin=-0.5, vmax=len(codes) - 0.5, shading="flat"
    )
    present = [r for r in codes if (table.reason == r).any()]
    handles = [
        Patch(
            facecolor=REASON_COLOURS[r],
            edgecolor="black",
            label=f"{REASON_LABELS[r]} ({int((table.reason == r).sum())})",
        )
        for r in present
    ]
    axes.legend(handles=handles, loc="upper left", fontsize="small", framealpha=0.9)
    reached, total = int(table.reached.sum()), table.grid.n_inside
    axes.set_title(f"Reached {reached} of {total} nodes in the tank")
    axes.set_xlabel(label)
    axes.set_ylabel("z ft")
    axes.set_aspect("equal")


def draw_tank(axes: Axes, model: Model) -> None:
    """The tank's cross-section in the x-z plane (floor, wall, dome, riser), feet."""
    tank = model.tank
    radius = tank.radius_ft
    angle = np.linspace(0.0, math.asin(radius / tank.dome_radius_ft), 100)
    dome_x = tank.dome_radius_ft * np.sin(angle)
    dome_z = tank.dome_center_z_ft + tank.dome_radius_ft * np.cos(angle)
    colour, width = "#455a64", 1.5
    axes.plot([0.0, radius, radius], [0.0, 0.0, tank.wall_height_ft], color=colour, lw=width)
    axes.plot(dome_x[::-1], dome_z[::-1], color=colour, lw=width)
    riser = tank.riser_radius_ft
    top = tank.riser_top_ft
    riser_bottom = tank.dome_center_z_ft + math.sqrt(tank.dome_radius_ft**2 - riser**2)
    for side in (riser, -riser):
        axes.plot([side, side], [riser_bottom, top], color=colour, lw=width)
    axes.axvline(0.0, color="#b0bec5", linewidth=0.8, linestyle=":")


def arm_examples(table: Table, count: int) -> np.ndarray:
    """Flat indices of up to `count` reached nodes spread over the table."""
    reached = np.flatnonzero(table.reached.reshape(-1))
    if reached.size <= count:
        return reached
    points = table.nodes.reshape(-1, 3)[reached]
    chosen = [int(np.argmin(points[:, 2] + points[:, 0]))]
    gap = np.linalg.norm(points - points[chosen[0]], axis=1)
    while len(chosen) < count:
        chosen.append(int(np.argmax(gap)))
        gap = np.minimum(gap, np.linalg.norm(points - points[chosen[-1]], axis=1))
    return reached[np.array(chosen)]


def draw_arms(axes: Axes, table: Table, model: Model, count: int = 5) -> None:
    """A few trained configurations drawn over the tank's cross-section (side view)."""
    draw_tank(axes, model)
    grid = table.grid
    nodes = table.nodes.reshape(-1, 3)
    h = np.hypot(nodes[:, 0], nodes[:, 1])
    axes.scatter(h[grid.inside.reshape(-1)], nodes[grid.inside.reshape(-1), 2], s=2, c="#cfd8dc")
    q = table.q.reshape(-1, 20)
    colours = ["#d32f2f", "#1976d2", "#388e3c", "#f57c00", "#7b1fa2", "#0097a7"]
    for k, node in enumerate(arm_examples(table, count)):
        points = model.chain_points(q[node])
        radial = np.hypot(points[:, 0], points[:, 1])
        colour = colours[k % len(colours)]
        axes.plot(radial, points[:, 2], "-o", color=colour, markersize=2.5, linewidth=1.8)
        axes.plot(h[node], nodes[node, 2], "x", color=colour, markersize=8)
    axes.set_title("Trained configurations (side view, radial distance)")
    axes.set_xlabel("radial distance ft")
    axes.set_ylabel("z ft")
    axes.set_aspect("equal")
    axes.set_xlim(-2.0, model.tank.radius_ft + 2.0)
    axes.set_ylim(-2.0, model.tank.riser_top_ft + 1.0)


def _figure(width: float, height: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=100, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def figures(table: Table, model: Model) -> dict[str, Figure]:
    """One figure per panel of `PANELS`."""
    drawers: dict[str, Callable[[Axes], None]] = {
        "error": lambda axes: draw_error(axes, table),
        "penalty": lambda axes: draw_penalty(axes, table),
        "reached": lambda axes: draw_reached(axes, table),
        "arms": lambda axes: draw_arms(axes, table, model),
    }
    out = {}
    for name, draw in drawers.items():
        figure = _figure(7.0, 6.0)
        draw(figure.add_subplot())
        out[name] = figure
    return out


def overview(table: Table, model: Model, title: str = "") -> Figure:
    """All four panels in one figure (for the web page's plot.png)."""
    figure = _figure(14.0, 11.0)
    grid = figure.subplots(2, 2)
    draw_error(grid[0, 0], table)
    draw_penalty(grid[0, 1], table)
    draw_reached(grid[1, 0], table)
    draw_arms(grid[1, 1], table, model)
    if title:
        figure.suptitle(title)
    return figure


def render_png(table: Table, model: Model | None = None, title: str = "") -> bytes:
    """The overview figure as PNG bytes; the model defaults to `default_model()`."""
    if model is None:
        model = default_model()
    buffer = io.BytesIO()
    overview(table, model, title).savefig(buffer, format="png")
    return buffer.getvalue()


def write_pngs(table: Table, model: Model, folder: Path, stem: str) -> list[Path]:
    """Write `STEM-PANEL.png` for every panel and `STEM.png` (the overview) into `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, figure in figures(table, model).items():
        path = folder / f"{stem}-{name}.png"
        figure.savefig(path, format="png")
        written.append(path)
    path = folder / f"{stem}.png"
    overview(table, model, stem).savefig(path, format="png")
    written.append(path)
    return written
