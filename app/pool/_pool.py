"""Bounded worker processes for the work that must never run where a time-critical thread
lives (the web tier's event loop and heartbeat, the controller's tick).

    pool = WorkerPool(LANES)                      # nothing runs yet
    pool.start()                                  # each lane spawns its processes
    pool.run("plot", render_table_png, path, model)      # in a worker; raises its errors
    await pool.run_async("ik", solve_ik_json, ...)       # the same from the event loop
    pool.close()

A *lane* is one kind of work with its own processes, so that one kind never queues behind
another (a 40-second picture never delays a sign-in): `workers` processes (its concurrency),
at most `queue` callers waiting for one (beyond: `WorkBusyError`, HTTP 429 with
`Retry-After`), and a time limit per call (beyond: the process is killed and replaced,
`WorkTimeoutError`, HTTP 503). A worker runs at `nice` above the station's processes (they
come first on a shared core) and ends when the station's process ends.

What a call sends is pickled: a module-level function and its arguments. Functions may keep
what is expensive to build (a table's IK) in the worker between calls (`_worker.cached`).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import anyio
import anyio.to_thread

from app.errors import WorkBusyError, WorkTimeoutError, WorkUnavailableError

log = logging.getLogger(__name__)

T = TypeVar("T")

START_TIMEOUT_S = 600.0
"""A worker that has not said it is ready in this long (compiling kernels) is replaced."""


@dataclass(frozen=True)
class Lane:
    """One kind of work. name: how callers name it. workers: processes (its concurrency).
    queue: callers that may wait for a free worker; the next is refused. timeout_s: the
    longest a call may take. retry_after_s: what a refusal tells the caller to wait.
    nice: how much lower than the station the worker runs. warm: a function the worker
    runs once at start (imports, compiled kernels)."""

    name: str
    workers: int = 1
    queue: int = 8
    timeout_s: float = 30.0
    retry_after_s: float = 1.0
    nice: int = 10
    warm: Callable[[], object] | None = None


class _Worker:
    """One worker process and its pipe."""

    def __init__(self, lane: Lane, context: Any) -> None:
        from app.pool._worker import run_worker

        self.conn, child = context.Pipe(duplex=True)
        self.process = context.Process(
            target=run_worker,
            args=(child, lane.nice, lane.warm),
            name=f"emma-work-{lane.name}",
            daemon=True,
        )
        self.process.start()
        child.close()
        self.ready = threading.Event()
        self.started = time.monotonic()
        threading.Thread(target=self._await_ready, name="emma-work-start", daemon=True).start()

    def _await_ready(self) -> None:
        """The worker says "ready" once warm (kernels loaded, the table's IK built)."""
        with contextlib.suppress(EOFError, OSError):
            if self.conn.poll(START_TIMEOUT_S):
                self.conn.recv()
        self.ready.set()

    def call(self, function: Callable[..., Any], args: tuple[Any, ...], timeout_s: float) -> Any:
        """Run `function(*args)` in the process: its value, or its exception raised here."""
        if not self.ready.wait(START_TIMEOUT_S):
            raise WorkTimeoutError("the worker did not start")
        self.conn.send((function, args))
        if not self.conn.poll(timeout_s):
            raise TimeoutError
        ok, value = self.conn.recv()
        if ok:
            return value
        raise value

    def kill(self) -> None:
        with contextlib.suppress(Exception):
            self.process.kill()
            self.process.join(timeout=2.0)
        with contextlib.suppress(Exception):
            self.conn.close()


class _LaneState:
    def __init__(self, lane: Lane) -> None:
        self.lane = lane
        self.idle: queue.Queue[_Worker] = queue.Queue()
        self.lock = threading.Lock()
        self.waiting = 0
        self.running = 0
        self.done = 0
        self.refused = 0
        self.timed_out = 0
        self.spawned = False
        self.workers: list[_Worker] = []
        # Threads that wait for this lane's workers: its own, never the shared ones.
        self.limiter = anyio.CapacityLimiter(lane.workers + lane.queue)


class WorkerPool:
    """The station's lanes of worker processes (see the module's docstring)."""

    def __init__(self, lanes: tuple[Lane, ...]) -> None:
        self._context = multiprocessing.get_context("spawn")
        self._lanes = {lane.name: _LaneState(lane) for lane in lanes}
        self._started = False
        self._closed = False
        self._start_lock = threading.Lock()

    def start(self, *, eager: bool = True) -> None:
        """Let the lanes work. eager: spawn every lane's workers now (they warm up in the
        background); else each lane's on its first call (tests that never need a lane do
        not pay for it). Idempotent."""
        with self._start_lock:
            if self._closed:
                return
            self._started = True
            if eager:
                for name in self._lanes:
                    self._spawn(name)

    def _spawn(self, name: str) -> None:
        state = self._lanes[name]
        with state.lock:
            if state.spawned:
                return
            state.spawned = True
        for _ in range(state.lane.workers):
            worker = _Worker(state.lane, self._context)
            state.workers.append(worker)
            state.idle.put(worker)

    def close(self) -> None:
        """End every worker (a call in progress fails with `WorkUnavailableError`)."""
        with self._start_lock:
            self._closed = True
        for state in self._lanes.values():
            while True:
                try:
                    state.idle.get_nowait().kill()
                except queue.Empty:
                    break

    def wait_ready(self, timeout_s: float) -> bool:
        """Wait until every spawned worker is warm; False after `timeout_s`."""
        deadline = time.monotonic() + timeout_s
        for state in self._lanes.values():
            for worker in list(state.workers):
                if not worker.ready.wait(max(0.0, deadline - time.monotonic())):
                    return False
        return True

    def lane(self, name: str) -> Lane:
        return self._lanes[name].lane

    def stats(self) -> dict[str, dict[str, int]]:
        """Per lane: waiting, running, done, refused and timed-out calls."""
        return {
            name: {
                "workers": s.lane.workers,
                "waiting": s.waiting,
                "running": s.running,
                "done": s.done,
                "refused": s.refused,
                "timed_out": s.timed_out,
            }
            for name, s in self._lanes.items()
        }

    # ------------------------------------------------------------------ calls

    def admit(self, name: str) -> None:
        """Take a place in lane `name`'s queue, or raise `WorkBusyError` (no wait)."""
        state = self._lanes[name]
        with state.lock:
            if state.waiting + state.running >= state.lane.workers + state.lane.queue:
                state.refused += 1
                raise WorkBusyError(
                    f"the station is busy with {name} work ({state.running} running, "
                    f"{state.waiting} waiting, at most {state.lane.queue} may wait); try "
                    f"again in {state.lane.retry_after_s:g} s",
                    retry_after_s=state.lane.retry_after_s,
                )
            state.waiting += 1

    def run(self, name: str, function: Callable[..., T], *args: Any) -> T:
        """`function(*args)` in a worker of lane `name`, in the caller's thread (which only
        waits). Raises what the function raised, `WorkBusyError` when the lane's queue is
        full, `WorkTimeoutError` past its time limit, `WorkUnavailableError` when closed."""
        self.admit(name)
        return self._run_admitted(name, function, args)

    async def run_async(self, name: str, function: Callable[..., T], *args: Any) -> T:
        """`run` for the event loop: admitted at once (or refused), then waited for in a
        thread of the lane's own (never one the routes need)."""
        self.admit(name)
        state = self._lanes[name]
        return await anyio.to_thread.run_sync(
            self._run_admitted, name, function, args, limiter=state.limiter
        )

    def _replace(self, state: _LaneState, worker: _Worker) -> _Worker:
        worker.kill()
        fresh = _Worker(state.lane, self._context)
        with state.lock:
            state.workers = [fresh if w is worker else w for w in state.workers]
        return fresh

    def _run_admitted(self, name: str, function: Callable[..., T], args: tuple[Any, ...]) -> T:
        state = self._lanes[name]
        lane = state.lane
        try:
            if self._closed or not self._started:
                raise WorkUnavailableError(
                    f"the station's {name} workers are not running"
                    + (" (it is shutting down)" if self._closed else "")
                )
            self._spawn(name)
            try:
                worker = state.idle.get(timeout=lane.timeout_s)
            except queue.Empty:
                state.refused += 1
                raise WorkBusyError(
                    f"no {name} worker came free within {lane.timeout_s:g} s; try again "
                    f"in {lane.retry_after_s:g} s",
                    retry_after_s=lane.retry_after_s,
                ) from None
        finally:
            with state.lock:
                state.waiting -= 1
        with state.lock:
            state.running += 1
        try:
            value = worker.call(function, args, lane.timeout_s)
        except TimeoutError:
            state.timed_out += 1
            log.warning("a %s call took over %g s: its worker is replaced", name, lane.timeout_s)
            worker = self._replace(state, worker)
            raise WorkTimeoutError(
                f"the {name} work took longer than its limit of {lane.timeout_s:g} s and "
                "was stopped"
            ) from None
        except (EOFError, OSError, BrokenPipeError) as error:
            log.warning("a %s worker was lost (%s): it is replaced", name, error)
            worker = self._replace(state, worker)
            raise WorkUnavailableError(f"the {name} worker was lost ({error}); try again") from None
        finally:
            with state.lock:
                state.running -= 1
                state.done += 1
            if self._closed:
                worker.kill()
            else:
                state.idle.put(worker)
        return value
