"""Compile every kernel before the station says it is ready.

numba compiles a kernel for each set of argument types at its first call (cached on disk
after the first start: loading takes a second or two, compiling from nothing up to a
minute). Left to the first command, that wait lands on the command path: the first robotic
target would wait, and with it everything queued behind it. `warm_up` makes the calls a
station makes, on a throwaway controller (a `FakeClock`, so no time passes) and the active
table's IK, so that afterwards `emma.arm._kernels.specializations()` does not grow:

    report = warm_up(model, ik)     # WarmUp(seconds=1.8, specializations=57)
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import math
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from emma.arm._kernels import specializations
from emma.arm.clearance import link_tank_clearances, pair_clearances, tank_clearances
from emma.arm.kinematics import tcp_and_jacobian
from emma.arm.tank import Box, Cylinder, WasteSurface
from emma.control.clock import FakeClock
from emma.control.controller import Controller
from emma.errors import EmmaError
from emma.ik._ik_kernels import CHUNK
from emma.ik.layer_cache import edge_cache_dir
from emma.motion.servo import FRAMES
from emma.world.file import World

if TYPE_CHECKING:
    from emma.arm.model import Model
    from emma.ik.table_ik import TableIK


class WarmUp(NamedTuple):
    """What `warm_up` took: seconds, and the kernel specializations now in the process."""

    seconds: float
    specializations: int


def _marker(large_batches: bool) -> Path:
    """The file that says a warm-up of this code, numba and cache folder has run on this
    machine (its kernels are then in numba's disk cache)."""
    import numba

    digest = hashlib.blake2b(digest_size=12)
    package = Path(__file__).resolve().parents[1]  # emma/
    kernels = sorted(package.rglob("_*kernels.py"))
    assert kernels, f"no kernel modules under {package}"
    for path in kernels:
        digest.update(path.relative_to(package).as_posix().encode() + path.read_bytes())
    # numba's cache is NUMBA_CACHE_DIR, else the __pycache__ beside the kernels: two clones
    # of the same code do not share it, so neither may they share the marker.
    cache = os.environ.get("NUMBA_CACHE_DIR") or str(package)
    digest.update(f"{numba.__version__} {cache}".encode())
    size = "large" if large_batches else "small"
    return edge_cache_dir() / f"warm-{digest.hexdigest()}-{size}.done"


def compiled_here() -> bool:
    """Whether a warm-up of this code has run on this machine (its kernels are cached)."""
    return _marker(False).exists() and _marker(True).exists()


@contextlib.contextmanager
def compiling(*, large_batches: bool = False) -> Iterator[None]:
    """Hold this machine's compile lock while kernels may be compiled (building a table's
    IK, a warm-up), unless a warm-up of the same code has run here already.

    On a first start every process of the station (the controller, the planner, the web
    tier, the workers) would compile the same kernels at once, on the same cores: one at a
    time, the first compiles and writes numba's cache, and the others load from it."""
    global _held
    marker = _marker(large_batches)
    if marker.exists() or _held:
        yield
        return
    marker.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    # One compiler per kind of warm-up (the controller's and the web tier's run side by
    # side, as two processes always have; the planner and the workers wait for theirs).
    with _holding, open(marker.with_suffix(".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if marker.exists():  # another process compiled meanwhile: load alongside the rest
            fcntl.flock(lock, fcntl.LOCK_UN)
            yield
            return
        _held = True
        try:
            yield
        finally:
            _held = False
            fcntl.flock(lock, fcntl.LOCK_UN)


_holding = threading.Lock()
_held = False
"""This process holds the compile lock (its threads nest inside one holder)."""


def warm_up(model: Model, ik: TableIK | None, *, large_batches: bool = False) -> WarmUp:
    """Call every kernel with the argument types the station uses.

    model: the robot. ik: the active table's IK (None: only the kinematics and the
    controller's teleop path). large_batches: also the batch sizes that spread over numba's
    threads (the web tier's bulk IK queries; the controller never makes them).
    """

    with compiling(large_batches=large_batches):
        report = _warm_up(model, ik, large_batches=large_batches)
    with contextlib.suppress(OSError):
        _marker(large_batches).touch()
    return report


def _warm_up(model: Model, ik: TableIK | None, *, large_batches: bool) -> WarmUp:
    started = time.perf_counter()
    q = np.asarray(Controller(model, None, clock=FakeClock()).state.q_commanded)
    for batch in (q, np.stack([q, q])):
        points = model.chain_points(batch)
        link_tank_clearances(model, points)
        tank_clearances(model, points)
        pair_clearances(model, points)
        model.link_frames(batch)
        model.tcp(batch)
    tcp_and_jacobian(model.arm, q)
    _drive(Controller(model, ik, clock=FakeClock()), ik)
    # The contents' kernels too, whatever the tank holds now: an engineer may put an
    # object in it later (`Controller.set_model`), and the next tick must not compile.
    _drive(Controller(sample_contents(model), None, clock=FakeClock()), None)
    if ik is not None:
        _query(ik, large_batches=large_batches)
    return WarmUp(time.perf_counter() - started, specializations())


def sample_contents(model: Model) -> Model:
    """`model` with a cylinder, a box and a waste surface in its tank (their kernels' types)."""
    r = model.tank.radius_ft
    axis = np.arange(-r - 1.0, r + 1.0 + 1e-9, 4.0)
    waste = WasteSurface((axis[0], axis[0]), 4.0, np.full((len(axis), len(axis)), 0.5))
    pipe = Cylinder("warm-up-pipe", (0.7 * r, 0.0, 1.0), (0.7 * r, 0.0, 10.0), 0.3)
    box = Box("warm-up-box", (-0.7 * r, 0.0, 1.5), (1.0, 1.0, 1.0))
    return World(name="warm-up", objects=(pipe, box), waste=waste).model(model)


def _drive(controller: object, ik: TableIK | None) -> None:
    """Teleop slews and jogs, then robotic paths (a short one and a re-plan), servo jogs,
    e-stop."""
    assert isinstance(controller, Controller)
    c = controller
    c.run_ticks(2)
    c.set_mode("teleop")
    targets = c.state.q11_commanded.copy()
    targets[0] += math.radians(2.0)
    targets[1] += math.radians(1.0)
    c.set_joint_targets(targets)
    c.run_ticks(10)
    c.jog(np.full(targets.shape, 0.01))
    c.run_ticks(5)
    c.set_mode("stopped")
    c.run_ticks(60)
    if ik is None:
        return
    c.set_mode("robotic")
    tcp = np.asarray(c.state.tcp_commanded_ft)
    for step_ft in (0.5, -1.0):
        target = tcp + np.array([step_ft, 0.3 * step_ft, 0.2 * step_ft])
        try:
            c.set_target(target)
        except EmmaError:
            # A table that cannot serve next to the home pose still gets its IK compiled.
            ik.solve(target[None])
        c.run_ticks(25)
    for frame in FRAMES:  # servo jogs: the look-ahead, the fan, each frame's turn
        try:
            c.servo((0.3, 0.1, -0.2), frame=frame, gripper_rad_s=0.1)
        except EmmaError:
            break
        c.run_ticks(5)
    with contextlib.suppress(EmmaError):
        c.servo((0.0, 0.0, 0.0))
    c.run_ticks(5)
    c.set_speed_scale(0.5)
    c.estop("warm-up")
    c.run_ticks(100)


def _query(ik: TableIK, *, large_batches: bool) -> None:
    """The IK queries of the API and the UI: one point and a batch, refined and raw."""
    # A reached node near the grid's middle: answered by the cells (the grid's centre
    # itself may lie where the table does not reach, or in an object: then every point
    # of the threaded batch would run the continuation, a minute for a world's 3-D table).
    nodes = ik.table.grid.nodes.reshape(-1, 3)
    reached = np.flatnonzero(ik.table.reached.reshape(-1))
    middle = nodes.mean(axis=0)
    if reached.size:
        inside = nodes[reached[np.argmin(np.linalg.norm(nodes[reached] - middle, axis=1))]]
    else:
        inside = middle
    outside = inside + 200.0
    sizes = (1, 7) + ((4 * 4096 + 1,) if large_batches else ())
    for n in sizes:
        points = np.repeat(inside[None], n, axis=0)
        # Outside points take the continuation, a few milliseconds each: every other one
        # in the small batches, one per thread's chunk in the large one (the same types;
        # half of 16 385 cost seconds of every start, in the web tier and each worker).
        points[:: 2 if n < CHUNK else CHUNK] = outside
        for refine in (True, False):
            ik.solve(points, refine=refine)
        ik.interpolate(points)
        ik.nearest(points)


__all__ = ["WarmUp", "warm_up"]
