"""The planner process: robotic targets and tasks planned beside the controller process,
never in it.

Planning a path takes milliseconds to seconds of Python and numpy (a sweep's gripper-down
configurations, routing round the tank's contents); in the controller process it would
share an interpreter with the tick, which could then wait for it. So the controller
process's command thread hands each plan to this process (`ProcessPlanning`, the
controller's `emma.motion.planning.Planning`) and only waits on a pipe. The plan comes back
pickled with its table IK named by key, not copied (`emma.ik.table_ik.TableIK.share`): it unpickles
onto the controller's own IK of the same table, and is installed (or dropped as stale)
exactly as a plan made in place.

    planning = ProcessPlanning(PlannerConfig(model, table_path, rate_hz, settings))
    planning.start()                    # spawns the process; it loads the table, warms up
    controller = Controller(model, ik, planning=planning)
    planning.set_context(model, path)   # another table or world (at rest)
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any

from emma.errors import EmmaError, StalePlanError

if TYPE_CHECKING:
    import numpy as np

    from emma.arm.model import Model
    from emma.control.controller import ControllerSettings
    from emma.ik.table_ik import TableIK
    from emma.motion.limiter import Limiter
    from emma.motion.planning import PlanKind, Speeds, TargetPlan, TaskPlan

log = logging.getLogger("emma.planner")

PLANNER_NICE = 5
"""The planner's nice: below the controller (its tick is SCHED_FIFO) and the web tier."""
START_TIMEOUT_S = 600.0
PLAN_TIMEOUT_S = 120.0
"""A plan that takes longer than this is given up (the planner is replaced)."""


class PlannerLostError(EmmaError):
    """The planner process did not answer (or died): the plan is refused, nothing moves."""


@dataclass(frozen=True)
class PlannerConfig:
    """What the planner is started with: the model, the table's file (None: no table),
    the controller's rate and settings (its limiter), and an artificial delay of every plan
    (tests and benchmarks only)."""

    model: Model
    table_path: Path | None
    rate_hz: float
    settings: ControllerSettings
    plan_delay_s: float = 0.0


# ---------------------------------------------------------------------- the process


class _Planner:
    def __init__(self, config: PlannerConfig) -> None:
        from emma.motion.limiter import Limiter
        from emma.motion.planning import LocalPlanning

        self.config = config
        self.model = config.model
        self.limiter = Limiter(config.model, 1.0 / config.rate_hz, config.settings.limiter)
        self.ik: TableIK | None = None
        self.planning = LocalPlanning(self._delayed() if config.plan_delay_s > 0 else None)
        self.set_context(config.model, config.table_path)

    def _delayed(self) -> Any:
        from emma.motion.follower import PathFollower

        delay = self.config.plan_delay_s

        def plan(*args: Any, **kwargs: Any) -> PathFollower:
            time.sleep(delay)
            return PathFollower.plan(*args, **kwargs)

        return plan

    def set_context(self, model: Model, table_path: Path | None) -> None:
        from emma.ik.table_ik import TableIK
        from emma.motion.limiter import Limiter
        from emma.tables.table import load_table

        self.model = model
        self.limiter = Limiter(model, 1.0 / self.config.rate_hz, self.config.settings.limiter)
        self.ik = None if table_path is None else TableIK(model, load_table(table_path, model))
        if self.ik is not None:
            self.ik.share()

    def plan(self, kind: str, key: str, args: tuple[Any, ...]) -> Any:
        ik = self.ik
        if ik is None or ik.share_key != key:
            raise StalePlanError(
                "the planner holds another table than the controller (it changed while the "
                "plan was asked for); nothing moved"
            )
        return self.planning.plan(kind, ik, self.limiter, self.model, *args)  # type: ignore[arg-type]


def run_planner(config: PlannerConfig, conn: Connection) -> None:
    """The planner process's main function."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(PLANNER_NICE)
    try:
        from emma.control.warmup import compiling, warm_up

        with compiling():
            planner = _Planner(config)
            warm_up(planner.model, planner.ik)
    except Exception as error:
        with contextlib.suppress(OSError):
            conn.send(("failed", f"{type(error).__name__}: {error}"))
        return
    conn.send(("ready",))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return  # the controller process is gone
        kind = message[0]
        if kind == "context":
            try:
                planner.set_context(message[1], message[2])
            except Exception:
                log.exception("the planner could not load the new table")
                planner.ik = None
            continue
        _, id, plan_kind, key, args = message
        try:
            answer: tuple[Any, ...] = (id, True, planner.plan(plan_kind, key, args))
        except EmmaError as error:
            answer = (id, False, error)
        except Exception as error:  # a plan never takes the planner down
            answer = (id, False, EmmaError(f"planning failed: {type(error).__name__}: {error}"))
        try:
            conn.send(answer)
        except (OSError, ValueError):
            return


# ---------------------------------------------------------------------- the controller's side


class ProcessPlanning:
    """`emma.motion.planning.Planning` in a planner process (see the module's docstring). Used by
    the controller process's command thread, one plan at a time."""

    def __init__(self, config: PlannerConfig) -> None:
        self._config = config
        self._context = (config.model, config.table_path)
        self._lock = threading.Lock()
        self._ids = 0
        self._conn: Connection | None = None
        self._process: Any = None

    def start(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Spawn the planner and wait until it has loaded the table and warmed up."""
        with self._lock:
            self._spawn(timeout_s)

    def _spawn(self, timeout_s: float) -> None:
        context = multiprocessing.get_context("spawn")
        conn, child = context.Pipe(duplex=True)
        model, table_path = self._context
        config = PlannerConfig(
            model, table_path, self._config.rate_hz, self._config.settings,
            self._config.plan_delay_s,
        )  # fmt: skip
        process = context.Process(
            target=run_planner, args=(config, child), name="emma-planner", daemon=True
        )
        process.start()
        child.close()
        if not conn.poll(timeout_s):
            process.kill()
            raise PlannerLostError(f"the planner did not start within {timeout_s:g} s")
        try:
            message = conn.recv()
        except EOFError:
            raise PlannerLostError(f"the planner exited (code {process.exitcode})") from None
        if message[0] != "ready":
            raise PlannerLostError(f"the planner could not start: {message[1]}")
        self._conn, self._process = conn, process

    def set_context(self, model: Model, table_path: Path | None) -> None:
        """Plan with another model (world) and table from now on."""
        with self._lock:
            self._context = (model, table_path)
            if self._conn is not None:
                with contextlib.suppress(OSError, ValueError):
                    self._conn.send(("context", model, table_path))

    def close(self) -> None:
        with self._lock:
            conn, process = self._conn, self._process
            self._conn = self._process = None
        if conn is not None:
            conn.close()
        if process is not None:
            process.join(timeout=2.0)
            if process.is_alive():
                process.kill()

    def _ask(self, kind: str, ik: TableIK, limiter: Limiter, args: tuple[Any, ...]) -> Any:
        with self._lock:
            if self._conn is None:
                self._spawn(START_TIMEOUT_S)
            conn = self._conn
            assert conn is not None
            self._ids += 1
            id = self._ids
            try:
                conn.send(("plan", id, kind, ik.share_key, args))
                answered = conn.poll(PLAN_TIMEOUT_S)
                reply = conn.recv() if answered else None
            except (EOFError, OSError) as error:
                reply, why = None, f"the planner was lost ({error})"
            else:
                why = f"the planner did not answer within {PLAN_TIMEOUT_S:g} s"
            if reply is None:
                self._replace()
                raise PlannerLostError(f"{why}; nothing moved: try again")
        answer_id, ok, value = reply
        assert answer_id == id
        if not ok:
            raise value
        value.follower.adopt(limiter)  # the controller's own limiter, not the planner's copy
        return value

    def _replace(self) -> None:
        process = self._process
        self._conn = self._process = None
        if process is not None and process.is_alive():
            process.kill()
        log.error("the planner is started again")

    def plan(
        self,
        kind: PlanKind,
        ik: TableIK,
        limiter: Limiter,
        model: Model,
        goal: np.ndarray,
        q11: np.ndarray,
        dq11: np.ndarray,
        speeds: Speeds,
    ) -> TargetPlan | TaskPlan:
        return self._ask(kind, ik, limiter, (goal, q11, dq11, speeds))
