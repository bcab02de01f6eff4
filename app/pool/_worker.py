"""A worker process of the pool: calls in, values (or exceptions) out, one at a time.

It lowers its own priority (the station's processes come first on a shared core), runs
its lane's warm-up, says it is ready, then serves calls until its pipe closes or the
station's process is gone. What a call's function builds and wants again (a table's IK)
it keeps with `cached`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import signal
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from multiprocessing.connection import Connection
from typing import Any, TypeVar

log = logging.getLogger("emma.work")

T = TypeVar("T")

CACHE_ENTRIES = 4
"""What a worker keeps between calls (tables' IK, models), least recently used dropped."""

_cache: OrderedDict[Hashable, Any] = OrderedDict()


def cached(key: Hashable, build: Callable[[], T]) -> T:
    """The value kept under `key` in this worker, built by `build()` the first time."""
    if key in _cache:
        _cache.move_to_end(key)
        return _cache[key]
    value = build()
    _cache[key] = value
    while len(_cache) > CACHE_ENTRIES:
        _cache.popitem(last=False)
    return value


def run_worker(conn: Connection, nice: int, warm: Callable[[], object] | None) -> None:
    """The process's main function."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the station's to handle
    with contextlib.suppress(OSError):
        os.nice(nice)
    parent = os.getppid()
    _watch_parent(parent, conn)
    if warm is not None:
        try:
            warm()
        except Exception:  # a failed warm-up costs speed, never the worker
            log.exception("worker warm-up failed")
    with contextlib.suppress(OSError):
        conn.send("ready")
    while True:
        try:
            function, args = conn.recv()
        except (EOFError, OSError):
            return
        try:
            answer: tuple[bool, Any] = (True, function(*args))
        except BaseException as error:
            answer = (False, _portable(error))
        try:
            conn.send(answer)
        except (OSError, ValueError):
            return
        except Exception as error:  # a value that does not pickle: say so, not hang
            conn.send((False, _portable(error)))


def _watch_parent(parent: int, conn: Connection) -> None:
    """End this process when the station's process is gone (an orphan serves nobody)."""

    def watch() -> None:
        while True:
            threading.Event().wait(1.0)
            if os.getppid() != parent:
                os._exit(0)

    threading.Thread(target=watch, name="emma-work-parent", daemon=True).start()


def _portable(error: BaseException) -> BaseException:
    """`error` if it survives pickling, else a RuntimeError that says what it was."""
    try:
        pickle.loads(pickle.dumps(error))
    except Exception:
        return RuntimeError(f"{type(error).__name__}: {error}")
    return error
