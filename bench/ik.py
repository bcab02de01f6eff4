"""Table IK against generic numerical IK, all in this process on the same targets.

Prints one JSON object. Peers:

- `table_raw`, `table_refined`: `emma.TableIK` without and with refinement;
- `scipy_fixed_seed`: scipy least squares (trust region, bounds = joint limits, analytic
  Jacobian of the coupled model) over the 10 positioning joints, always from one seed;
- `scipy_warm`: the same, started from the previous solution along paths and loops;
- `ikpy`: ikpy on the URDF of `emma.arm.urdf`. ikpy knows no mimic joints, so it gets the free
  chain (the 18 joints between the base and the TCP; the jaws are off that chain) and may
  break the stage coupling: the JSON says how often it does.

Figures: single-query latency (p50, p99 of single calls, repeated; machine noise shows as
the spread between repeats), batch throughput, TCP error at the nodes, at the centres of
full cells and at random targets in reached cells (median, p99, max in inches, share
within 1 inch; also off the table's seams, cells whose corners differ by more than 20 deg
in a joint), the largest joint step per 0.1-inch TCP step along random straight paths,
the joint drift after closed loops, the share of answers that break the coupling, the
limits or the clearances, and paths planned by `emma.motion.paths.plan_path` between random
targets (time, largest TCP error). Ratios compare peers measured here, in this run.

    python bench/ik.py [--table tables/default.npz] [--targets 10000] [--paths 100]
    python bench/ik.py --workspace [--workspace-targets 4000]

The workspace section (`workspace` in the JSON; `--workspace` runs only it and writes
bench/results/ik_workspace.json): targets uniform in the volume of the table's annulus
(every azimuth), answered by the table IK with and without the continuation beyond the
reached cells (`TableIK(extrapolate=...)`); every refusal of the hull-only IK is searched
by `emma.training.reachability.nearest_legal` (least squares from many starts, all 10 positioning
joints free, judged by `is_legal`), which says which refusals a legal arm reaches and how
near an unreachable target it can get. Figures: the share answered, the share refused
though reachable, latency of single extrapolated and unreachable queries, the nearest
point's distance against the search's, joint steps along paths from the hull out to the
extrapolated targets.

Without --table it uses tables/default.npz, or trains a table on the default grid when
there is none (and says so).
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import statistics
import sys
import tempfile
import time
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable
from contextlib import redirect_stderr
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from emma import TableIK, default_model, load_table
from emma.arm import _kernels as core_kernels
from emma.arm.kinematics import tcp_and_jacobian, wrap_angle
from emma.arm.model import Model
from emma.arm.spec import (
    FIRST_JOINT_OF_INDEPENDENT,
    INDEPENDENT_OF_JOINT,
    JOINT_NAMES,
    N_POSITIONING,
)
from emma.arm.symmetry import twins
from emma.tables.table import Table
from emma.training.reachability import least_joint_change, nearest_legal

INCH = 1.0 / 12.0
STEP_FT = 0.1 * INCH
DEFAULT_TABLE = Path(__file__).resolve().parents[1] / "tables" / "default.npz"
RESULTS = Path(__file__).resolve().parent / "results"
POSITIONING = list(FIRST_JOINT_OF_INDEPENDENT[:10])
GOALS = {
    "raw_p99_us": 50.0,
    "refined_p99_us": 300.0,
    "raw_batch_per_s": 1_000_000,
    "refined_error_in": 0.001,
    "refined_error_share": 0.999,
}


# ------------------------------------------------------------------ peers


class ScipyIK:
    """scipy least squares over the 10 positioning joints of the coupled model."""

    def __init__(self, model: Model, seed_q10: np.ndarray) -> None:
        self.model = model
        self.seed_q10 = seed_q10
        self.lower = model.independent_lower[:10]
        self.upper = model.independent_upper[:10]

    def solve(self, target: np.ndarray, start_q: np.ndarray | None = None) -> np.ndarray:
        """q20 (rad) for a world target (3,) ft, from `start_q` (20,) or the fixed seed."""
        model = self.model

        def residual(q10: np.ndarray) -> np.ndarray:
            return model.tcp(model.expand(q10)) - target

        def jacobian(q10: np.ndarray) -> np.ndarray:
            return tcp_and_jacobian(model.arm, model.expand(q10))[1]

        start = self.seed_q10 if start_q is None else start_q[POSITIONING]
        start = np.clip(start, self.lower, self.upper)
        fit = least_squares(
            residual,
            start,
            jac=jacobian,
            bounds=(self.lower, self.upper),
        )
        return model.expand(fit.x)


class IkpyIK:
    """ikpy on the exported URDF (feet), free chain of the 18 joints up to the TCP."""

    def __init__(self, model: Model, seed_q: np.ndarray) -> None:
        import ikpy.chain

        from emma.arm.spec import CHAIN_POINT_NAMES
        from emma.arm.urdf import write_urdf

        self.model = model
        folder = tempfile.mkdtemp(prefix="emma-bench-")
        path = write_urdf(model, os.path.join(folder, "emma.urdf"), units="ft")
        root = ET.parse(path).getroot()
        parent_of: dict[str, tuple[str, str]] = {
            str(j.find("child").get("link")): (  # type: ignore[union-attr]
                str(j.get("name")),
                str(j.find("parent").get("link")),  # type: ignore[union-attr]
            )
            for j in root.findall("joint")
        }
        elements: list[str] = []
        link = CHAIN_POINT_NAMES[-1]
        while link in parent_of:
            joint, parent = parent_of[link]
            elements += [link, joint]
            link = parent
        elements = [link, *elements[::-1]]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            probe = ikpy.chain.Chain.from_urdf_file(str(path), base_elements=elements)
            active = [lk.joint_type != "fixed" for lk in probe.links]
            self.chain = ikpy.chain.Chain.from_urdf_file(
                str(path), base_elements=elements, active_links_mask=active
            )
        self.index = [
            JOINT_NAMES.index(lk.name) if lk.name in JOINT_NAMES else -1 for lk in self.chain.links
        ]
        self.n_free = sum(active)
        self.seed = self.to_chain(seed_q)

    def to_chain(self, q: np.ndarray) -> np.ndarray:
        return np.array([q[i] if i >= 0 else 0.0 for i in self.index])

    def solve(self, target: np.ndarray, start_q: np.ndarray | None = None) -> np.ndarray:
        """q20 (rad; jaws 0) for a world target (3,) ft, from `start_q` or the seed."""
        start = self.seed if start_q is None else self.to_chain(start_q)
        with warnings.catch_warnings(), redirect_stderr(io.StringIO()):
            warnings.simplefilter("ignore")
            angles = self.chain.inverse_kinematics(target, initial_position=start)
        q = np.zeros(20)
        for value, i in zip(angles, self.index, strict=True):
            if i >= 0:
                q[i] = value
        return q


# ------------------------------------------------------------------ targets


def cylindrical(r: np.ndarray, z: np.ndarray, phi: np.ndarray | float) -> np.ndarray:
    return np.stack(np.broadcast_arrays(r * np.cos(phi), r * np.sin(phi), z), axis=-1)


def random_targets(ik: TableIK, n: int, rng: np.random.Generator) -> np.ndarray:
    """n random world targets in the reached cells (uniform in r, z and azimuth)."""
    axes = ik.table.grid.axes
    found: list[np.ndarray] = []
    while sum(len(f) for f in found) < n:
        r = rng.uniform(axes[0][0], axes[0][-1], 4 * n)
        z = rng.uniform(axes[-1][0], axes[-1][-1], 4 * n)
        p = cylindrical(r, z, rng.uniform(-math.pi, math.pi, 4 * n))
        found.append(p[ik.contains(p)])
    return np.concatenate(found)[:n]


def cell_centres(table: Table) -> np.ndarray:
    """Centres of the cells whose 4 corners are reached (plane table, azimuth 0)."""
    reached = table.reached
    full = reached[:-1, :-1] & reached[1:, :-1] & reached[:-1, 1:] & reached[1:, 1:]
    x, z = table.grid.axes
    cx, cz = 0.5 * (x[:-1] + x[1:]), 0.5 * (z[:-1] + z[1:])
    X, Z = np.meshgrid(cx, cz, indexing="ij")
    return np.stack([X[full], np.zeros(int(full.sum())), Z[full]], axis=-1)


def random_paths(
    ik: TableIK, n: int, length_ft: float, rng: np.random.Generator
) -> list[np.ndarray]:
    """n straight paths (r, z, phi linear) of `length_ft`, sampled every 0.1 inch, inside."""
    paths: list[np.ndarray] = []
    steps = round(length_ft / STEP_FT)
    while len(paths) < n:
        start = random_targets(ik, 1, rng)[0]
        r0, z0, phi0 = math.hypot(start[0], start[1]), start[2], math.atan2(start[1], start[0])
        direction = rng.normal(size=3)
        direction[2] /= r0  # phi in radians: r dphi is feet
        direction /= math.sqrt(direction[0] ** 2 + direction[1] ** 2 + (r0 * direction[2]) ** 2)
        t = np.linspace(0.0, length_ft, steps + 1)[:, None]
        rzphi = np.array([r0, z0, phi0]) + t * direction
        points = cylindrical(rzphi[:, 0], rzphi[:, 1], rzphi[:, 2])
        if np.abs(rzphi[:, 2]).max() < math.pi and ik.contains(points).all():
            paths.append(points)
    return paths


def closed_loop(ik: TableIK, radius_ft: float) -> np.ndarray:
    """A circle in the (r, z) plane round the middle of the reached region, 0.1-inch steps,
    whose last point is exactly its first."""
    nodes = ik.table.nodes[ik.table.reached]
    centre = nodes[np.argmin(np.linalg.norm(nodes - nodes.mean(axis=0), axis=1))]
    steps = round(2 * math.pi * radius_ft / STEP_FT)
    angle = np.linspace(0.0, 2 * math.pi, steps + 1)
    loop = cylindrical(
        centre[0] + radius_ft * np.cos(angle), centre[2] + radius_ft * np.sin(angle), 0.2
    )
    loop[-1] = loop[0]
    assert ik.contains(loop).all(), "the loop must lie in the reached cells"
    return loop


# ------------------------------------------------------------------ measures


SEAM_DEG = 20.0


def corner_spread_deg(ik: TableIK, points: np.ndarray) -> np.ndarray:
    """Per target: the largest range of one joint (deg) over its cell's reached corners."""
    return np.degrees(ik.cell_spread(ik.grid_coordinates(points)))


def planned_paths(ik: TableIK, n: int, rng: np.random.Generator) -> dict[str, Any]:
    """plan_path between random pairs of targets in the reached cells."""
    from emma.motion.paths import plan_path

    ends = random_targets(ik, 2 * n, rng).reshape(n, 2, 3)
    starts = ik.solve(ends[:, 0]).q
    times, errors, routed = [], [], []
    for q0, target in zip(starts, ends[:, 1], strict=True):
        start = time.perf_counter()
        path = plan_path(ik, q0, target)
        times.append(time.perf_counter() - start)
        errors.append(path.max_error_ft / INCH)
        routed.append(path.routed)
    error = np.array(errors)
    return {
        "n": n,
        "plan_ms_p50": 1e3 * float(np.median(times)),
        "plan_ms_max": 1e3 * max(times),
        "routed_share": float(np.mean(routed)),
        "max_error_in_median": float(np.median(error)),
        "max_error_in_max": float(error.max()),
        "within_0.001in_share": float(np.mean(error <= 0.001)),
    }


def error_summary(model: Model, q: np.ndarray, targets: np.ndarray) -> dict[str, Any]:
    error_in = np.linalg.norm(model.tcp(q) - targets, axis=-1) / INCH
    return {
        "n": len(error_in),
        "median_in": float(np.median(error_in)),
        "p99_in": float(np.percentile(error_in, 99)),
        "max_in": float(error_in.max()),
        "within_1in_share": float(np.mean(error_in <= 1.0)),
        "within_0.001in_share": float(np.mean(error_in <= 0.001)),
    }


def breaks(model: Model, q: np.ndarray) -> dict[str, float]:
    """Shares of configurations that break the coupling, the limits or the clearances."""
    coupled = q[:, POSITIONING][:, list(INDEPENDENT_OF_JOINT[:18])]
    coupling = np.abs(q[:, :18] - coupled).max(axis=1) > 1e-9
    limits = ~model.within_limits(q)
    legal = model.is_legal(q)
    return {
        "coupling_broken_share": float(coupling.mean()),
        "limits_broken_share": float(limits.mean()),
        "not_legal_share": float((~legal).mean()),
    }


def latency_us(
    solve: Callable[[np.ndarray], Any], targets: np.ndarray, repeats: int
) -> dict[str, Any]:
    """p50 and p99 of single calls (us): per repeat over all targets; median of repeats."""
    p50, p99 = [], []
    for _ in range(repeats):
        times = np.empty(len(targets))
        for k, target in enumerate(targets):
            start = time.perf_counter()
            solve(target)
            times[k] = time.perf_counter() - start
        p50.append(float(np.percentile(times, 50)) * 1e6)
        p99.append(float(np.percentile(times, 99)) * 1e6)
    return {
        "p50": statistics.median(p50),
        "p99": statistics.median(p99),
        "p99_min": min(p99),
        "p99_max": max(p99),
        "n": len(targets),
        "repeats": repeats,
    }


def throughput(
    solve: Callable[[np.ndarray], Any], targets: np.ndarray, repeats: int
) -> dict[str, float]:
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        solve(targets)
        wall.append(len(targets) / (time.perf_counter() - start))
        cpu.append(len(targets) / max(time.process_time() - start_cpu, 1e-9))
    return {
        "median_per_s": statistics.median(wall),
        "max_per_s": max(wall),
        "cpu_median_per_s": statistics.median(cpu),
    }


def path_steps_deg(solutions: list[np.ndarray]) -> dict[str, float]:
    """Largest joint step (deg) per 0.1-inch TCP step: per path, then over the paths."""
    largest = np.array([np.degrees(np.abs(np.diff(q, axis=0)).max()) for q in solutions])
    return {
        "n_paths": len(largest),
        "median_deg": float(np.median(largest)),
        "p90_deg": float(np.percentile(largest, 90)),
        "max_deg": float(largest.max()),
    }


def along(
    solve: Callable[[np.ndarray, np.ndarray | None], np.ndarray], points: np.ndarray, warm: bool
) -> np.ndarray:
    """Solve every point of a path in order; warm: start each from the previous answer."""
    out = np.empty((len(points), 20))
    previous: np.ndarray | None = None
    for k, point in enumerate(points):
        out[k] = solve(point, previous if warm else None)
        previous = out[k]
    return out


# ------------------------------------------------------------------ the workspace edge


def annulus_targets(ik: TableIK, n: int, rng: np.random.Generator) -> np.ndarray:
    """n targets uniform in the volume of the table's annulus (plane tables: r and z over
    the grid, every azimuth; volume tables: uniform in the grid's box)."""
    axes = ik.table.grid.axes
    if not ik.is_plane:
        return rng.uniform([a[0] for a in axes], [a[-1] for a in axes], (n, 3))
    r = np.sqrt(rng.uniform(axes[0][0] ** 2, axes[0][-1] ** 2, n))
    z = rng.uniform(axes[1][0], axes[1][-1], n)
    return cylindrical(r, z, rng.uniform(-math.pi, math.pi, n))


def _summary(values: np.ndarray, scale: float = 1.0) -> dict[str, float | None]:
    if not len(values):
        return {"median": None, "p90": None, "max": None, "n": 0}
    v = np.asarray(values) * scale
    return {
        "median": float(np.median(v)),
        "p90": float(np.percentile(v, 90)),
        "max": float(v.max()),
        "n": len(v),
    }


def _finite_summary(values: np.ndarray) -> dict[str, float | None]:
    """`_summary` of the finite values (a floor is NaN where no start reached)."""
    values = np.asarray(values)
    return _summary(values[np.isfinite(values)])


def _joint_steps_deg(q: np.ndarray) -> np.ndarray:
    """Largest joint change between consecutive configurations `(M, 20)` (deg; angles
    the short way round, so the mast's -180 and 180 deg are one pose)."""
    dq = wrap_angle(np.diff(q, axis=0))
    return np.degrees(np.abs(dq).max(axis=1))


def _joint_steps_ms(model: Model, q: np.ndarray) -> np.ndarray:
    """The time the limiter needs for each step between consecutive configurations
    `(M, 20)`: its slowest joint's change at that joint's velocity limit (ms)."""
    dq = wrap_angle(np.diff(q, axis=0))
    return 1e3 * (np.abs(dq) / model.velocity_limits).max(axis=1)


def hull_paths_steps_deg(ik: TableIK, targets: np.ndarray) -> dict[str, Any]:
    """Per extrapolated target, the straight path (0.1-in steps) from 0.3 ft inside the
    hull's nearest point out to it: the largest joint step inside and beyond the hull.
    A step over 0.1 deg is sampled again 100 times finer: where its largest part is still
    over half of it, it is a jump (a discontinuity), else a steep but continuous stretch;
    jumps are counted apart in seam cells (where the branch switch is the table's known
    discontinuity, which `emma.motion.paths` goes round) and elsewhere."""
    inside, beyond = [], []
    floors: list[tuple[float, ...]] = []
    floors_ms: list[tuple[float, ...]] = []
    jumps = {"in_seam_cells": 0, "elsewhere": 0}
    where: list[dict[str, Any]] = []  # each jump: the path's target, the step, where
    for target in targets:
        coords = ik.grid_coordinates(target)
        hull = ik.nearest_grid(coords)  # the hull's nearest point (the target is beyond)
        out = coords - hull
        unit = out / max(float(np.linalg.norm(out)), 1e-12)
        start = hull - 0.3 * unit
        n = int(np.ceil(np.linalg.norm(coords - start) / STEP_FT)) + 1
        t = np.linspace(0.0, 1.0, n)[:, None]
        rz = start + t * (coords - start)
        phi = math.atan2(target[1], target[0])
        points = cylindrical(rz[:, 0], rz[:, 1], phi) if ik.is_plane else rz
        result = ik.solve(points)
        steps = _joint_steps_deg(result.q)
        crossing = result.extrapolated[1:] | result.extrapolated[:-1]
        if (~crossing).any():
            inside.append(steps[~crossing].max())
        if crossing.any():
            beyond.append(steps[crossing].max())
        last_inside = int(np.argmax(result.extrapolated)) - 1
        if last_inside >= 0:
            floors.append(_against_floor(ik, result.q, points, last_inside, in_time=False))
            floors_ms.append(_against_floor(ik, result.q, points, last_inside, in_time=True))
        k = int(np.argmax(steps))
        if steps[k] > 0.1:
            fine = points[k] + np.linspace(0.0, 1.0, 101)[:, None] * (points[k + 1] - points[k])
            if _joint_steps_deg(ik.solve(fine).q).max() > 0.5 * steps[k]:
                seam = ik.in_seam_cell(ik.grid_coordinates(points[k : k + 2])).any()
                jumps["in_seam_cells" if seam else "elsewhere"] += 1
                where.append(
                    {
                        "target_grid_ft": [float(c) for c in coords],
                        "at_grid_ft": [float(c) for c in ik.grid_coordinates(points[k])],
                        "step_deg": float(steps[k]),
                        "in_seam_cell": bool(seam),
                    }
                )
    beyond_deg = np.array(beyond)
    floor = np.array(floors).reshape(-1, 5)
    ours, beyond_floor, path_floor, inside_max, _ = floor.T
    ours_ms, floor_ms, _, inside_ms, inside_floor_ms = np.array(floors_ms).reshape(-1, 5).T
    return {
        "step_in": 0.1,
        "inside_0.3ft_max_deg": _summary(np.array(inside)),
        "beyond_max_deg": _summary(beyond_deg),
        "paths_with_a_step_over_1_deg": int((beyond_deg > 1.0).sum()),
        "paths_with_a_jump": jumps,
        "jumps": where,
        "floor": {
            "what": "least largest joint change from the last answer inside the reached "
            "cells to any configuration (within the joint limits) reaching the path's end, "
            "per 0.1-in step beyond (emma.training.reachability.least_joint_change, a local search "
            "from 5 starts): no continuous IK that keeps that answer steps less",
            "floor_beyond_deg": _summary(beyond_floor),
            "beyond_max_over_floor": _summary(ours / beyond_floor),
            "paths_where_no_ik_matches_inside": int((path_floor > inside_max).sum()),
            "paths_where_no_ik_matches_inside_what": "the floor from the path's start "
            "(0.3 ft inside), spread over every step of the path, exceeds the path's largest "
            "step inside the reached cells",
            "paths": len(floor),
        },
        "limiter_time": {
            "what": "the same paths in the time the limiter needs per 0.1-in step (the "
            "slowest joint's change at its velocity limit, ms), against the floor of that "
            "time (least_joint_change scaled by the velocity limits); inside, the floor is "
            "from the path's start to the last answer inside, so that beyond over inside "
            "splits into the floors' ratio (what the arm needs) and ours over the floor "
            "beyond against the same inside (what the IK adds)",
            "inside_ms": _summary(inside_ms),
            "beyond_ms": _summary(ours_ms),
            "floor_beyond_ms": _summary(floor_ms),
            "beyond_over_floor": _summary(ours_ms / floor_ms),
            "beyond_over_inside": _summary(ours_ms / inside_ms),
            "paths_beyond_no_slower_than_inside": int((ours_ms <= inside_ms).sum()),
            # Where an IK stepping beyond at the floor would be no slower than ours inside.
            "paths_floor_beyond_no_slower_than_inside": int((floor_ms <= inside_ms).sum()),
            "paths": len(ours_ms),
            # Beyond over inside, split per path into what the arm needs (the floors) and
            # what the IK adds over them (ours over the floor, beyond against inside).
            "floor_inside_ms": _finite_summary(inside_floor_ms),
            "inside_over_floor": _finite_summary(inside_ms / inside_floor_ms),
            "floor_beyond_over_floor_inside": _finite_summary(floor_ms / inside_floor_ms),
            "over_floor_beyond_over_over_floor_inside": _finite_summary(
                (ours_ms / floor_ms) / (inside_ms / inside_floor_ms)
            ),
        },
    }


def _against_floor(
    ik: TableIK, q: np.ndarray, points: np.ndarray, last_inside: int, in_time: bool
) -> tuple[float, ...]:
    """One path's figures against its floor (`least_joint_change`): our largest step
    beyond, the floor per step from the last answer inside, the floor per step from the
    path's start over the whole path, our largest step inside, and the floor per step
    inside (from the path's start to the last answer inside; NaN when that is the start)
    (0.1-in steps; deg, or with in_time the limiter's ms at the velocity limits)."""
    model = ik.model
    q10 = model.reduce(q)[:, :N_POSITIONING]
    steps = _joint_steps_ms(model, q) if in_time else _joint_steps_deg(q)
    scale = model.independent_velocity_limits[:N_POSITIONING] if in_time else None
    unit = 1e3 if in_time else math.degrees(1.0)
    plane = math.atan2(points[-1, 1], points[-1, 0])  # a plane table's mirror plane

    def floor(start: int, end: int) -> float:
        """The floor from our answer at step start to the target at step end, per step."""
        starts = twins(q10[end], plane, with_mirror=ik.is_plane)[None]
        change = least_joint_change(
            model, q10[start : start + 1], points[end : end + 1], starts, scale
        )[0]
        return unit * float(change) / (end - start)

    last = len(points) - 1
    return (
        float(steps[last_inside:].max()),
        floor(last_inside, last),
        floor(0, last),
        float(steps[:last_inside].max()) if last_inside else float("nan"),
        floor(0, last_inside) if last_inside else float("nan"),
    )


def workspace(
    model: Model, table: Table, n: int, rng: np.random.Generator, repeats: int, seed: int
) -> dict[str, Any]:
    """The workspace figures (see the module docstring)."""
    ik = TableIK(model, table)
    hull_ik = TableIK(model, table, extrapolate=False)
    targets = annulus_targets(ik, n, rng)
    ik.solve(targets[:50])  # compile outside the timing
    before, after = hull_ik.solve(targets), ik.solve(targets)
    refused = np.flatnonzero(~before.ok)
    started = time.perf_counter()
    search = nearest_legal(model, targets[refused], seed=seed)
    search_s = time.perf_counter() - started
    reachable = np.zeros(n, dtype=bool)
    reachable[refused] = search.exact
    reachable |= before.ok
    exhaustive_ft = np.zeros(n)
    exhaustive_ft[refused] = search.distance_ft
    # The answers: legal, exact, what they name.
    extrapolated = np.flatnonzero(after.extrapolated & after.ok)
    out = np.flatnonzero(~after.ok & (after.reason == "out of workspace"))
    unreachable = out[~reachable[out]]
    ours_ft = np.linalg.norm(after.nearest_ft - targets, axis=-1)
    hull_ft = np.linalg.norm(before.nearest_ft - targets, axis=-1)
    again = ik.solve(after.nearest_ft[out]) if len(out) else None
    inside = targets[after.ok & ~after.extrapolated][:500]
    return {
        "targets": n,
        "region": {
            "r_ft": [float(table.grid.axes[0][0]), float(table.grid.axes[0][-1])],
            "z_ft": [float(table.grid.axes[-1][0]), float(table.grid.axes[-1][-1])],
            "sampling": "uniform in volume, every azimuth",
        },
        "answered_share": {
            "hull_only": float(before.ok.mean()),
            "with_continuation": float(after.ok.mean()),
        },
        "reachable_share": float(reachable.mean()),
        "refused_but_reachable_share": {
            "hull_only": float((reachable & ~before.ok).mean()),
            "with_continuation": float((reachable & ~after.ok).mean()),
        },
        "answered_beyond_the_search": int((after.ok & ~reachable).sum()),
        "answered_before_refused_after": int((before.ok & ~after.ok).sum()),
        "extrapolated": {
            "share_of_targets": float(len(extrapolated) / n),
            "hull_distance_ft": _summary(after.hull_distance_ft[extrapolated]),
            "error_in": _summary(after.error_ft[extrapolated], 12.0),
            "legal": bool(model.is_legal(after.q[extrapolated]).all()),
            # How far the answers turn the mast off the target's azimuth (a plane table's
            # nodes cannot: their mast is the azimuth).
            "mast_off_azimuth_deg": _summary(
                np.degrees(
                    np.abs(
                        np.remainder(
                            after.q[extrapolated, 0]
                            - np.arctan2(targets[extrapolated, 1], targets[extrapolated, 0])
                            + math.pi,
                            2 * math.pi,
                        )
                        - math.pi
                    )
                )
            ),
            "latency_us": latency_us(ik.solve, targets[extrapolated], repeats),
        },
        "inside_refined_latency_us": latency_us(ik.solve, inside, repeats),
        "unreachable": {
            "share_of_targets": float(len(unreachable) / n),
            "nearest_minus_exhaustive_in": _summary(
                ours_ft[unreachable] - exhaustive_ft[unreachable], 12.0
            ),
            "nearest_over_0.1_in_beyond_exhaustive": int(
                ((ours_ft[unreachable] - exhaustive_ft[unreachable]) * 12.0 > 0.1).sum()
            ),
            "hull_nearest_minus_exhaustive_in": _summary(
                hull_ft[unreachable] - exhaustive_ft[unreachable], 12.0
            ),
            "nearest_points_answered_again_share": (
                float(again.ok.mean()) if again is not None else None
            ),
            "nearest_legal": bool(model.is_legal(after.q[out]).all()) if len(out) else None,
            "latency_us": latency_us(ik.solve, targets[unreachable][:100], 1),
        },
        "continuity": hull_paths_steps_deg(ik, targets[extrapolated]),
        "search": {
            "method": "emma.training.reachability.nearest_legal: 8 screened + 8 random starts, "
            "least squares (joint limits as bounds, clearances 0.001 ft above the legal "
            "ones as residuals), judged by is_legal; exact within 1e-4 ft",
            "targets": len(refused),
            "seconds": search_s,
            "fk_evaluations": search.fk_evaluations,
        },
    }


# ------------------------------------------------------------------ the run


def load(path: Path | None, model: Model) -> tuple[Table, str]:
    if path is not None:
        return load_table(path, model), str(path)
    if DEFAULT_TABLE.exists():
        return load_table(DEFAULT_TABLE, model), "tables/default.npz"
    from emma.tables.grid import default_plane_grid
    from emma.training.trainer import train

    return train(model, default_plane_grid(), seed=0), "trained in this run (no tables/default.npz)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--table", type=Path, default=None)
    parser.add_argument(
        "--targets", type=int, default=10_000, help="random targets for the table IK"
    )
    parser.add_argument("--peer-targets", type=int, default=100, help="random targets for scipy")
    parser.add_argument("--ikpy-targets", type=int, default=20, help="random targets for ikpy")
    parser.add_argument("--paths", type=int, default=100)
    parser.add_argument("--path-ft", type=float, default=0.25, help="length of each random path")
    parser.add_argument("--planned", type=int, default=50, help="paths planned by plan_path")
    parser.add_argument("--loops", type=int, default=10)
    parser.add_argument("--loop-radius-ft", type=float, default=0.15)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--workspace-targets", type=int, default=4000, help="targets for the workspace edge"
    )
    parser.add_argument(
        "--workspace",
        action="store_true",
        help="only the workspace section; also writes bench/results/ik_workspace.json",
    )
    args = parser.parse_args(argv)
    started = time.perf_counter()
    model = default_model()
    table, table_source = load(args.table, model)
    if args.workspace:
        figures = workspace(
            model, table, args.workspace_targets, np.random.default_rng(args.seed),
            args.repeats, args.seed,
        )  # fmt: skip
        figures["setup"] = _setup(table, table_source, started, argv)
        text = json.dumps(_rounded(figures), indent=2)
        (RESULTS / "ik_workspace.json").write_text(text + "\n")
        print(text)
        return 0
    ik = TableIK(model, table)
    rng = np.random.default_rng(args.seed)
    targets = random_targets(ik, args.targets, rng)
    nodes = table.nodes[table.reached]
    centres = cell_centres(table) if table.grid.kind == "plane" else np.empty((0, 3))
    paths = random_paths(ik, args.paths, args.path_ft, rng)
    loop = closed_loop(ik, args.loop_radius_ft)
    loops = np.concatenate([loop[:-1]] * args.loops + [loop[-1:]])

    # The fixed seed of the generic peers: the table's configuration nearest the middle.
    middle = np.argmin(np.linalg.norm(nodes - nodes.mean(axis=0), axis=1))
    seed_q = table.q[table.reached][middle]
    scipy_ik = ScipyIK(model, seed_q[POSITIONING])
    ikpy_ik = IkpyIK(model, seed_q)

    raw = lambda p: ik.solve(p, refine=False)  # noqa: E731
    refined = lambda p: ik.solve(p)  # noqa: E731
    refined(targets[:20000])  # compile and warm up outside the timing
    raw(targets[:20000])
    results: dict[str, Any] = {}

    # Latency: single calls on the same targets (the table's on many, the peers' on fewer).
    single = targets[: min(2000, len(targets))]
    few, fewer = targets[: args.peer_targets], targets[: args.ikpy_targets]
    latency = {
        "table_raw": latency_us(raw, single, args.repeats),
        "table_refined": latency_us(refined, single, args.repeats),
        "scipy_fixed_seed": latency_us(scipy_ik.solve, few[:30], 1),
        "ikpy": latency_us(ikpy_ik.solve, fewer[:8], 1),
    }
    batch = np.concatenate([targets] * max(1, 200_000 // len(targets)))
    results["latency_us"] = latency
    results["batch_throughput"] = {
        "n": len(batch),
        "table_raw": throughput(raw, batch, args.repeats),
        "table_refined": throughput(refined, batch, args.repeats),
        "table_interpolation_only": throughput(ik.interpolate, batch, args.repeats),
        "scipy_fixed_seed_per_s": 1e6 / latency["scipy_fixed_seed"]["p50"],
        "ikpy_per_s": 1e6 / latency["ikpy"]["p50"],
    }

    # Accuracy: nodes, cell centres, random targets.
    q_scipy = np.array([scipy_ik.solve(p) for p in few])
    q_ikpy = np.array([ikpy_ik.solve(p) for p in fewer])
    accuracy: dict[str, Any] = {}
    for name, points in (("nodes", nodes), ("cell_centres", centres), ("random", targets)):
        if not len(points):
            continue
        accuracy[name] = {
            "table_raw": error_summary(model, raw(points).q, points),
            "table_refined": error_summary(model, refined(points).q, points),
        }
    # Cells across a seam of the table (corners more than 20 deg apart in some joint): no
    # interpolation between two IK branches is near the target; the others separately.
    seam = corner_spread_deg(ik, targets) > SEAM_DEG
    accuracy["random"]["seam_share"] = float(seam.mean())
    accuracy["random"]["table_refined_off_seams"] = error_summary(
        model, refined(targets[~seam]).q, targets[~seam]
    )
    accuracy["random"]["scipy_fixed_seed"] = error_summary(model, q_scipy, few)
    accuracy["random"]["ikpy"] = error_summary(model, q_ikpy, fewer)
    results["tcp_error"] = accuracy
    results["breaks"] = {
        "table_raw": breaks(model, raw(targets).q),
        "table_refined": breaks(model, refined(targets).q),
        "scipy_fixed_seed": breaks(model, q_scipy),
        "ikpy": breaks(model, q_ikpy),
        "ikpy_free_joints": ikpy_ik.n_free,
    }

    # Continuity: the largest joint step per 0.1-inch TCP step along the random paths.
    q_paths_refined = [refined(p).q for p in paths]
    q_paths_warm = [along(scipy_ik.solve, p, True) for p in paths]
    steps = {
        "step_in": 0.1,
        "path_ft": args.path_ft,
        "table_raw": path_steps_deg([raw(p).q for p in paths]),
        "table_refined": path_steps_deg(q_paths_refined),
        "scipy_warm": path_steps_deg(q_paths_warm),
        "scipy_fixed_seed": path_steps_deg([along(scipy_ik.solve, p, False) for p in paths[:10]]),
        "ikpy_warm": path_steps_deg([along(ikpy_ik.solve, p[::6], True) for p in paths[:3]]),
    }
    steps["scipy_fixed_seed"]["note"] = "first 10 paths"
    steps["ikpy_warm"]["note"] = "0.6-inch steps (every 6th point) on 3 paths: ikpy is slow"
    results["joint_step_per_tcp_step"] = steps
    largest = lambda qs: np.array([np.abs(np.diff(q, axis=0)).max() for q in qs])  # noqa: E731
    largest_refined, largest_warm = largest(q_paths_refined), largest(q_paths_warm)
    smaller_on = float(np.mean(largest_refined < largest_warm))
    # Per path, our largest step over the warm peer's: where it is not smaller, by how much.
    step_ratio = largest_refined / np.maximum(largest_warm, 1e-300)

    results["planned_paths"] = planned_paths(ik, args.planned, rng)

    # Drift: the same closed loop run `loops` times; the change of the configuration.
    loop_table = refined(loops).q
    loop_scipy = along(scipy_ik.solve, loops, True)
    per_loop = len(loop) - 1
    results["drift_after_loops"] = {
        "loops": args.loops,
        "steps_per_loop": per_loop,
        "loop_radius_ft": args.loop_radius_ft,
        "table_refined_deg": float(np.degrees(np.abs(loop_table[-1] - loop_table[0]).max())),
        "table_raw_deg": float(np.degrees(np.abs(raw(loops).q[-1] - raw(loops).q[0]).max())),
        "scipy_warm_deg": float(np.degrees(np.abs(loop_scipy[-1] - loop_scipy[0]).max())),
        "scipy_warm_after_each_loop_deg": [
            float(np.degrees(np.abs(loop_scipy[k * per_loop] - loop_scipy[0]).max()))
            for k in range(1, args.loops + 1)
        ],
    }

    table_step = steps["table_refined"]["max_deg"]
    results["ratios"] = {
        "scipy_latency_over_refined_p50": latency["scipy_fixed_seed"]["p50"]
        / latency["table_refined"]["p50"],
        "ikpy_latency_over_refined_p50": latency["ikpy"]["p50"] / latency["table_refined"]["p50"],
        "scipy_warm_step_over_refined_max": steps["scipy_warm"]["max_deg"] / table_step,
        "refined_step_smaller_on_share_of_paths": smaller_on,
        "refined_over_warm_largest_step_per_path": {
            "median": float(np.median(step_ratio)),
            "p90": float(np.percentile(step_ratio, 90)),
            "max": float(step_ratio.max()),
        },
    }
    random_refined = accuracy["random"]["table_refined"]
    results["goals"] = {
        "raw_p99_under_50_us": latency["table_raw"]["p99"] < GOALS["raw_p99_us"],
        "refined_p99_under_300_us": latency["table_refined"]["p99"] < GOALS["refined_p99_us"],
        "raw_batch_at_least_1e6_per_s": results["batch_throughput"]["table_raw"]["median_per_s"]
        >= GOALS["raw_batch_per_s"],
        "refined_error_under_0.001in_for_99.9pct": random_refined["within_0.001in_share"]
        >= GOALS["refined_error_share"],
        "drift_exactly_zero": results["drift_after_loops"]["table_refined_deg"] == 0.0,
        "every_step_smaller_than_warm_peer": smaller_on == 1.0
        and steps["table_refined"]["max_deg"] < steps["scipy_warm"]["max_deg"],
    }
    results["workspace"] = workspace(
        model, table, args.workspace_targets, rng, args.repeats, args.seed
    )
    results["setup"] = _setup(table, table_source, started, argv)
    print(json.dumps(_rounded(results), indent=2))
    return 0


def _setup(table: Table, source: str, started: float, argv: list[str] | None) -> dict[str, Any]:
    return {
        "table": source,
        "grid": table.grid.describe(),
        "n_reached": int(table.reached.sum()),
        "numba": core_kernels.AVAILABLE,
        "load_average": list(os.getloadavg()),
        "cpu_count": os.cpu_count(),
        "seconds": time.perf_counter() - started,
        "command": "python bench/ik.py " + " ".join(sys.argv[1:] if argv is None else argv),
    }


def _rounded(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(f"{float(value):.4g}")
    if isinstance(value, np.bool_):
        return bool(value)
    return value


if __name__ == "__main__":
    sys.exit(main())
