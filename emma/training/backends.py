"""Where the tiles of a tiled training run (`emma.training.tiles`) are trained.

One interface, three backends:

- `InlineBackend`: in this process, one tile after another (tests, small grids);
- `LocalBackend`: a pool of worker processes on this machine, one per core by default
  (`concurrent.futures.ProcessPoolExecutor`, spawn: a worker imports only `emma`);
- `RayBackend`: tasks on a Ray cluster (`pip install 'emma-station[ray]'`): an address
  ``ray://host:port`` (Ray Client), ``auto`` (the cluster this machine belongs to), or none
  (a local cluster of `workers` CPUs started for the run and stopped after it).

All run the same scheduler (`Backend.run`): a tile is sent once every tile of its halo is
done; as results come back they are taken in, and the tiles they free are sent. A tile
whose worker dies (a killed process, a lost node) is sent again, up to `MAX_RETRIES`
times; the run fails, naming the tile, only after that. Cancel is polled every
`POLL_S` seconds; it stops the running tiles at once (workers are killed, Ray tasks
force-cancelled). A tile's result depends only on its task, so which worker ran it, or how
often, never changes the table.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from concurrent.futures.process import BrokenProcessPool
from typing import TYPE_CHECKING, Any, Literal

from emma.errors import CancelledError, ConfigurationError, EmmaError
from emma.training.tile import train_tile

if TYPE_CHECKING:
    from emma.arm.model import Model
    from emma.training.tile import Step, TileResult, TileTask
    from emma.training.trainer import CancelCallback

BackendKind = Literal["inline", "local", "ray"]
BACKENDS: tuple[BackendKind, ...] = ("inline", "local", "ray")
MAX_RETRIES = 3
"""Times a tile is sent again after its worker died, before the run fails."""
POLL_S = 0.2
WORKER_NICENESS = 19
"""Tile workers run at the lowest priority: the controller and the web tier come first."""
MAX_WORKERS = 1024


class WorkerLostError(EmmaError):
    """A tile's worker died more than `MAX_RETRIES` times."""


class _LostError(Exception):
    """A worker died under a tile (internal: the scheduler retries it)."""


def _check_workers(workers: int | None) -> int:
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ConfigurationError(
            f"workers must be a whole number in 1 .. {MAX_WORKERS}; got {workers!r}"
        )
    return workers


class Backend:
    """The scheduler; subclasses say how a task is sent and how results come back."""

    kind: BackendKind = "inline"

    def __init__(self, workers: int | None = 1) -> None:
        self.workers = _check_workers(workers)

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "workers": self.workers}

    # ---------------------------------------------------------------- the primitives

    def _open(self, model: Model) -> None:
        """Get the workers ready for tiles of `model`."""

    def _send(self, task: TileTask) -> Any:
        """Start a task; a handle for `_collect`."""
        raise NotImplementedError

    def _collect(self, handles: list[Any]) -> list[tuple[Any, TileResult | BaseException]]:
        """Wait up to `POLL_S` for handles to finish; each finished one with its result, or
        `_LostError` when its worker died, or the error its task raised."""
        raise NotImplementedError

    def _stop(self, handles: list[Any]) -> None:
        """Stop the running tasks `handles` at once (cancel, error)."""

    def _close(self) -> None:
        """Release the workers at the end of a run."""

    # ---------------------------------------------------------------- the scheduler

    def run(
        self,
        model: Model,
        *,
        ready: Callable[[], list[Step]],
        task: Callable[[Step], TileTask],
        take: Callable[[Step, TileResult], None],
        start: Callable[[Step], None],
        cancel: CancelCallback | None,
    ) -> int:
        """Run every step of the plan: `ready()` gives the steps whose inputs are done,
        `start` marks one sent, `task` builds its work, `take` takes its result in.
        Returns how many times a step was sent again after its worker died."""
        self._open(model)
        running: dict[Any, tuple[Step, TileTask]] = {}
        tries: dict[Step, int] = {}
        retried = 0
        try:
            while True:
                if cancel is not None and cancel():
                    raise CancelledError(f"training cancelled with {len(running)} tiles running")
                for tile in ready():
                    start(tile)
                    work = task(tile)
                    running[self._send(work)] = (tile, work)
                if not running:
                    return retried
                for handle, outcome in self._collect(list(running)):
                    tile, work = running.pop(handle)
                    if isinstance(outcome, _LostError):
                        tries[tile] = tries.get(tile, 0) + 1
                        if tries[tile] > MAX_RETRIES:
                            raise WorkerLostError(
                                f"{tile} lost its worker {tries[tile]} times ({outcome}); giving up"
                            )
                        retried += 1
                        running[self._send(work)] = (tile, work)
                    elif isinstance(outcome, BaseException):
                        raise outcome
                    else:
                        take(tile, outcome)
        except BaseException:
            self._stop(list(running))
            raise
        finally:
            self._close()


class InlineBackend(Backend):
    """Every tile in this process, in plan order."""

    kind: BackendKind = "inline"

    def __init__(self, workers: int | None = 1) -> None:
        super().__init__(1)
        self._model: Model | None = None
        self._cancel: CancelCallback | None = None
        self._queue: list[TileTask] = []

    def run(self, model: Model, **kwargs: Any) -> int:
        self._cancel = kwargs.get("cancel")
        return super().run(model, **kwargs)

    def _open(self, model: Model) -> None:
        self._model = model

    def _send(self, task: TileTask) -> Any:
        self._queue.append(task)
        return task.number

    def _collect(self, handles: list[Any]) -> list[tuple[Any, TileResult | BaseException]]:
        assert self._model is not None
        work = self._queue.pop(0)
        try:
            return [(work.number, train_tile(self._model, work, self._cancel))]
        except CancelledError as error:
            return [(work.number, error)]


# ------------------------------------------------------------------ local process pool

_WORKER_MODEL: Model | None = None


def _watch_parent(parent: int) -> None:
    """A tile worker ends when the process that started it is gone (never an orphan)."""
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(0)


def _init_local_worker(model: Model, parent: int) -> None:
    import signal

    global _WORKER_MODEL
    # Ctrl-C is for the parent, which cancels the run (and stops the workers itself).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(WORKER_NICENESS)
    _WORKER_MODEL = model
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def _local_tile(task: TileTask) -> TileResult:
    assert _WORKER_MODEL is not None, "worker not initialised"
    return train_tile(_WORKER_MODEL, task)


class LocalBackend(Backend):
    """A pool of `workers` processes on this machine (default: one per core)."""

    kind: BackendKind = "local"

    def __init__(self, workers: int | None = None) -> None:
        super().__init__(workers)
        self._pool: ProcessPoolExecutor | None = None
        self._model: Model | None = None

    def _open(self, model: Model) -> None:
        import multiprocessing

        self._model = model
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_local_worker,
            initargs=(model, os.getpid()),
        )

    def worker_pids(self) -> list[int]:
        """The pool's worker processes (for tests that kill one)."""
        processes = getattr(self._pool, "_processes", None) or {}
        return sorted(processes)

    def _send(self, task: TileTask) -> Any:
        if self._pool is None:  # a broken pool was dropped: a new one for the retries
            assert self._model is not None
            self._open(self._model)
        assert self._pool is not None
        return self._pool.submit(_local_tile, task)

    def _collect(self, handles: list[Any]) -> list[tuple[Any, TileResult | BaseException]]:
        done, _ = wait_futures(handles, timeout=POLL_S, return_when=FIRST_COMPLETED)
        out: list[tuple[Any, TileResult | BaseException]] = []
        broken = False
        for future in done:
            assert isinstance(future, Future)
            error = future.exception()
            if isinstance(error, BrokenProcessPool):
                broken = True
                out.append((future, _LostError("a worker process died")))
            else:
                out.append((future, error if error is not None else future.result()))
        if broken:
            # Every task of a broken pool fails; the pool is replaced on the next send.
            self._kill()
            self._pool = None
        return out

    def _kill(self) -> None:
        # ProcessPoolExecutor cannot kill its workers before Python 3.14
        # (`terminate_workers`); a cancel must not wait for a tile to finish.
        for pid in self.worker_pids():
            with contextlib.suppress(OSError):
                os.kill(pid, 9)
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)

    def _stop(self, handles: list[Any]) -> None:
        self._kill()
        self._pool = None

    def _close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


# ------------------------------------------------------------------ Ray


def _ray_module() -> Any:
    try:
        import ray
    except ImportError as error:
        raise ConfigurationError(
            "the ray backend needs Ray: pip install 'emma-station[ray]' (or pip install ray)"
        ) from error
    return ray


def _ray_tile(model: Model, task: TileTask) -> TileResult:
    with contextlib.suppress(OSError):
        os.nice(WORKER_NICENESS)
    return train_tile(model, task)


class RayBackend(Backend):
    """Tiles as Ray tasks. address: ``ray://host:port``, ``auto`` or None (a local cluster
    of `workers` CPUs for this run). A tile whose worker or node dies is retried by this
    scheduler (Ray's own task retries are off, so every retry is counted)."""

    kind: BackendKind = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        super().__init__(workers)
        if address is not None and not (
            address == "auto" or address.startswith("ray://") or ":" in address
        ):
            raise ConfigurationError(
                f"a Ray address is 'auto', 'ray://host:port' or 'host:port'; got {address!r}"
            )
        self.address = address
        self._ray: Any = None
        self._started = False
        self._remote: Any = None
        self._model_ref: Any = None

    def describe(self) -> dict[str, Any]:
        return {**super().describe(), "address": self.address}

    def _open(self, model: Model) -> None:
        ray = _ray_module()
        self._ray = ray
        if not ray.is_initialized():
            options: dict[str, Any] = {"ignore_reinit_error": True, "log_to_driver": False}
            if self.address is None:
                options.update(num_cpus=self.workers, include_dashboard=False)
            else:
                options["address"] = self.address
            ray.init(**options)
            self._started = True
        self._remote = ray.remote(max_retries=0, num_cpus=1)(_ray_tile)
        self._model_ref = ray.put(model)

    def _send(self, task: TileTask) -> Any:
        return self._remote.remote(self._model_ref, task)

    def _collect(self, handles: list[Any]) -> list[tuple[Any, TileResult | BaseException]]:
        ray = self._ray
        done, _ = ray.wait(handles, num_returns=1, timeout=POLL_S)
        out: list[tuple[Any, TileResult | BaseException]] = []
        lost = (
            ray.exceptions.WorkerCrashedError,
            ray.exceptions.NodeDiedError,
            ray.exceptions.ObjectLostError,
            ray.exceptions.LocalRayletDiedError,
        )
        for ref in done:
            try:
                out.append((ref, ray.get(ref)))
            except lost as error:
                out.append((ref, _LostError(type(error).__name__)))
            except ray.exceptions.RayTaskError as error:
                cause = error.as_instanceof_cause()
                out.append((ref, cause if isinstance(cause, BaseException) else error))
        return out

    def _stop(self, handles: list[Any]) -> None:
        for ref in handles:
            with contextlib.suppress(Exception):
                self._ray.cancel(ref, force=True)

    def _close(self) -> None:
        if self._started and self._ray is not None:
            self._ray.shutdown()
            self._started = False


def make_backend(
    kind: str = "local", *, workers: int | None = None, address: str | None = None
) -> Backend:
    """A backend by name ("inline", "local" or "ray"); workers: processes or Ray CPUs
    (default: every core of this machine); address: the Ray cluster (ray only)."""
    if kind not in BACKENDS:
        raise ConfigurationError(f"backend must be one of {', '.join(BACKENDS)}; got {kind!r}")
    if address is not None and kind != "ray":
        raise ConfigurationError(f"an address is for the ray backend only; got backend {kind!r}")
    if kind == "inline":
        return InlineBackend()
    if kind == "local":
        return LocalBackend(workers)
    return RayBackend(workers, address)
