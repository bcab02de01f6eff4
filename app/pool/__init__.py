"""The station's heavy work, in bounded worker processes (see `app.pool._pool`).

    from app.pool import WorkerPool, station_lanes
    pool = WorkerPool(station_lanes(settings))

Lanes of the station (`station_lanes`):

    sign-in   argon2 hashing of a password (1 process, no numba)
    plot      a table's picture (matplotlib, tens of seconds for a big table); the
              recordings' summaries (the UI's Recordings folder)
    ik        bulk `POST /ik` queries (the table's IK kept per worker)
    plan      previews (`/plan`, the UI's Go), sweep rasters, a world edit's table impact
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

from app.pool._pool import Lane, WorkerPool

if TYPE_CHECKING:
    from app.pool.tasks import IkContext
    from app.settings import Settings

__all__ = ["Lane", "WorkerPool", "station_lanes"]


def station_lanes(settings: Settings, context: IkContext | None = None) -> tuple[Lane, ...]:
    """The lanes an `emma serve` station runs, from its settings; the IK lanes warm up
    on `context` (the active table), so that its first query finds its IK built."""
    from app.access.passwords import warm_argon2
    from app.pool import tasks

    warm = functools.partial(tasks.warm_kernels, context)
    return (
        Lane("sign-in", workers=1, queue=8, timeout_s=10.0, retry_after_s=1.0, nice=5,
             warm=warm_argon2),
        Lane("plot", workers=1, queue=4, timeout_s=300.0, retry_after_s=10.0, nice=10),
        # The IK and planning lanes run at the normal priority: below the door, the web
        # tier and the tick, level with other programs (their answers are awaited).
        Lane("ik", workers=settings.ik_concurrency, queue=8, timeout_s=60.0, retry_after_s=2.0,
             nice=0, warm=warm),
        Lane("plan", workers=settings.plan_workers, queue=8, timeout_s=60.0,
             retry_after_s=1.0, nice=0, warm=warm),
    )  # fmt: skip
