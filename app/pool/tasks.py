"""What the station's worker processes run: each a module-level function of plain,
picklable arguments, so that the web tier only sends a call and waits.

The IK tasks name their table by an `IkContext` (the file, its version, the model it is
checked against): a worker loads the table and builds its IK once and keeps it
(`app.pool._worker.cached`), so only the first call after an activation or an edit of the
world pays for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from app.recorder.read import FileSummary
    from emma.arm.model import Model
    from emma.ik.table_ik import TableIK
    from emma.motion.limiter import LimiterSettings
    from emma.motion.preview import PlanPreview
    from emma.motion.sweep import SweepPlan


@dataclass(frozen=True)
class IkContext:
    """A table's IK as a worker builds it: the file and its version (mtime_ns, size), and
    the model (tank contents included) it is checked against."""

    table_path: Path
    stamp: tuple[int, int]
    model_hash: str
    model: Model

    @classmethod
    def of(cls, table_path: Path, model: Model) -> IkContext:
        stat = Path(table_path).stat()
        return cls(Path(table_path), (stat.st_mtime_ns, stat.st_size), model.hash, model)

    def ik(self) -> TableIK:
        """The table's IK in this worker (built on first use, then kept)."""
        from app.pool._worker import cached

        def build() -> TableIK:
            from emma.ik.table_ik import TableIK
            from emma.tables.table import load_table

            return TableIK(self.model, load_table(self.table_path, self.model))

        return cached(("ik", self.table_path, self.stamp, self.model_hash), build)


# ---------------------------------------------------------------------- warm-ups


def warm_kernels(context: IkContext | None = None) -> None:
    """Load (or compile) the kernels, and the IK of `context`, before the first call."""
    from emma.arm.model import default_model
    from emma.control.warmup import compiling, warm_up

    with compiling(large_batches=True):
        if context is None:
            warm_up(default_model(), None, large_batches=True)
            return
        warm_up(context.model, context.ik(), large_batches=True)


# ---------------------------------------------------------------------- tables and IK


def render_table_png(table_path: Path, model: Model, title: str) -> bytes:
    """The table's picture (`emma.tables.plotting.render_png`)."""
    from emma.tables.plotting import render_png
    from emma.tables.table import load_table

    return render_png(load_table(table_path, model), model, title=title)


def ik_answer(context: IkContext, raw: bytes) -> bytes | list[dict[str, Any]]:
    """`POST /ik`: the request body parsed and checked (`IKIn`), solved, and the answer
    as JSON bytes; or the body's problems (pydantic's errors) when it is not valid."""
    from pydantic import ValidationError

    from app.api.convert import ik_json
    from app.api.schemas.requests import IKIn

    try:
        body = IKIn.model_validate_json(raw)
    except ValidationError as error:
        return [dict(item) for item in error.errors(include_url=False, include_context=False)]
    result = context.ik().solve(np.asarray(body.points_ft, dtype=float), refine=body.refine)
    return ik_json(result, include_raw=body.include_raw)


def preview(
    context: IkContext,
    rate_hz: float,
    limiter_settings: LimiterSettings,
    q11: Any,
    target_ft: Any,
    tcp_speed_ft_s: float,
    tcp_acceleration_ft_s2: float,
    speed_scale: float,
) -> PlanPreview:
    """What a robotic target would do from `q11` (`emma.motion.preview.preview_target`)."""
    from emma.motion.limiter import Limiter
    from emma.motion.preview import preview_target

    limiter = Limiter(context.model, 1.0 / rate_hz, limiter_settings)
    return preview_target(
        context.ik(),
        limiter,
        q11=np.asarray(q11, dtype=float),
        target_ft=np.asarray(target_ft, dtype=float),
        tcp_speed_ft_s=tcp_speed_ft_s,
        tcp_acceleration_ft_s2=tcp_acceleration_ft_s2,
        speed_scale=speed_scale,
    )


def sweep(
    context: IkContext,
    region_ft: tuple[float, float, float, float],
    spacing_ft: float,
    standoff_ft: float,
) -> SweepPlan:
    """A sweep's raster (`emma.motion.sweep.plan_sweep`)."""
    from emma.motion.sweep import plan_sweep

    return plan_sweep(
        context.ik(),
        region_ft,
        spacing_ft=spacing_ft,
        standoff_ft=standoff_ft,
    )


# ---------------------------------------------------------------------- recordings


def recording_summaries(folder: Path) -> list[FileSummary]:
    """What each recording of `folder` holds, oldest first (`app.recorder.read.summaries`:
    a file without a summary, the one being written, is read through)."""
    from app.recorder.read import summaries

    return summaries(folder)
