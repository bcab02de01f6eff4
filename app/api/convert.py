"""Station objects -> response schemas (feet, degrees). One function per schema."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from datetime import UTC, datetime
from importlib import metadata
from typing import TYPE_CHECKING, Any

import numpy as np
import orjson

from app.api.schemas.responses import (
    ClearanceOut,
    DriveOut,
    JobLinks,
    JointMotionOut,
    JointOut,
    PlanOut,
    PointOut,
    ServoOut,
    SpreadOut,
    StateOut,
    TableDetailOut,
    TableOut,
    TaskOut,
    TimingOut,
    TrainingJobOut,
)
from emma.arm.spec import INDEPENDENT_JOINT_NAMES
from emma.control.controller import ControllerState
from emma.errors import EmmaError
from emma.ik.table_ik import IKResult
from emma.motion.preview import PlanPreview

if TYPE_CHECKING:
    from app.jobs import JobRecord
    from app.station import Station
    from app.tables import TableEntry

API_PREFIX = "/api/v1"


def station_version() -> str:
    """The installed package's version."""
    try:
        return metadata.version("emma-station")
    except metadata.PackageNotFoundError:
        return "0.0.0"


def _time(seconds: float | None) -> datetime | None:
    return None if seconds is None else datetime.fromtimestamp(seconds, tz=UTC)


def job_url(job_id: str) -> str:
    return f"{API_PREFIX}/training-jobs/{job_id}"


def table_url(name: str) -> str:
    return f"{API_PREFIX}/tables/{name}"


def progress_fraction(progress: dict[str, Any] | None, status: str) -> float | None:
    """0..1: the share of the grid's nodes reached so far (`TrainingProgress`); 1 once
    succeeded. Training has no known number of passes, so this is what can be counted."""
    if status == "succeeded":
        return 1.0
    if not progress:
        return 0.0 if status in ("queued", "running") else None
    reached, total = progress.get("nodes_reached"), progress.get("nodes_total")
    if isinstance(reached, int | float) and isinstance(total, int | float) and total > 0:
        return max(0.0, min(1.0, float(reached) / float(total)))
    return None


def job_out(record: JobRecord) -> TrainingJobOut:
    url = job_url(record.id)
    return TrainingJobOut(
        id=record.id,
        name=record.name,
        status=record.status,
        created_at=_time(record.created_at),  # type: ignore[arg-type]
        started_at=_time(record.started_at),
        finished_at=_time(record.finished_at),
        progress=record.progress,
        fraction=progress_fraction(record.progress, record.status),
        table=record.table,
        error=record.error,
        cancel_requested=record.cancel_requested,
        request=record.spec,
        links=JobLinks(
            self=url,
            events=f"{url}/events",
            cancel=f"{url}/cancel",
            table=table_url(record.table) if record.table else None,
        ),
    )


def table_out(station: Station, entry: TableEntry, *, detail: bool = False) -> TableOut:
    """A table's figures; a file that cannot be loaded is listed with its `error`."""
    active = station.active_table.name == entry.name
    common: dict[str, Any] = {
        "name": entry.name,
        "source": entry.source,
        "active": active,
        "url": table_url(entry.name),
        "plot_url": f"{table_url(entry.name)}/plot.png",
    }
    try:
        summary = station.tables.summary(entry.name)
    except EmmaError as error:
        common.update(grid=None, stats=None, error=str(error))
        if detail:
            raise
        return TableOut(**common)
    common.update(grid=summary.grid, stats=summary.stats)
    if detail:
        return TableDetailOut(**common, meta=summary.meta)
    return TableOut(**common)


def point_out(point_ft: np.ndarray | None) -> PointOut | None:
    if point_ft is None:
        return None
    x, y, z = (float(v) for v in point_ft)
    return PointOut(x_ft=x, y_ft=y, z_ft=z)


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def state_out(
    station: Station,
    *,
    after_tick: int | None = None,
    state: ControllerState | None = None,
) -> StateOut:
    """A controller state in degrees and feet: `state`, or with `after_tick` the first
    state published after that tick (a command's answer shows its effect), else the
    latest."""
    if state is None:
        state = station.controller.state if after_tick is None else station.state_after(after_tick)
    return state_body(state, active_table=station.active_table.name)


def state_body(state: ControllerState, *, active_table: str) -> StateOut:
    """`StateOut` of a controller state, with the name of the table the station runs."""
    tcp = point_out(state.tcp_ft)
    assert tcp is not None
    return StateOut(
        tick=state.tick,
        time_s=state.time_s,
        mode=state.mode,
        angles_deg=np.degrees(state.q_measured).tolist(),
        measured_deg=np.degrees(state.q_measured).tolist(),
        commanded_deg=np.degrees(state.q_commanded).tolist(),
        velocities_deg_s=np.degrees(state.dq_commanded).tolist(),
        measured_velocities_deg_s=np.degrees(state.dq_measured).tolist(),
        joint_targets_deg=dict(
            zip(INDEPENDENT_JOINT_NAMES, np.degrees(state.joint_targets).tolist(), strict=True)
        ),
        tcp_ft=tcp,
        tcp_commanded_ft=point_out(state.tcp_commanded_ft),
        target_ft=point_out(state.target_ft),
        ik_error_ft=_finite_or_none(state.ik_error_ft),
        speed_scale=state.speed_scale,
        active_limits=list(state.limits),
        stop_reasons=list(state.stop_reasons),
        estop=state.estopped,
        estop_received_s=state.estop_received_s,
        fault=state.fault,
        at_rest=state.at_rest,
        planning=state.planning,
        clearance=ClearanceOut(
            tank_ft=_finite_or_none(state.tank_clearance_ft),
            self_ft=_finite_or_none(state.self_clearance_ft),
        ),
        path_length_ft=_finite_or_none(state.path_length_ft),
        path_progress_ft=_finite_or_none(state.path_progress_ft),
        following_error_deg=math.degrees(state.following_error_rad),
        rejected=state.rejected,
        task=None if state.task is None else TaskOut(**asdict(state.task)),
        operator=state.operator,
        active_table=active_table,
        tick_period_ms=state.tick_period_s * 1e3,
        late_ticks=state.late_ticks,
        missed_ticks=state.missed_ticks,
        worst_tick_ms=state.worst_tick_s * 1e3,
        worst_period_ms=state.worst_period_s * 1e3,
        drive=drive_out(state),
        servo=servo_out(state),
    )


def servo_out(state: ControllerState) -> ServoOut | None:
    """`ServoOut` of a state's servo jog (None before the first jog)."""
    servo = state.servo
    if servo is None:
        return None
    start, tcp = point_out(servo.start_ft), point_out(servo.tcp_ft)
    assert start is not None and tcp is not None
    return ServoOut(
        jog=servo.jog,
        frame=servo.frame,  # type: ignore[arg-type]
        active=servo.active,
        commanded_ft_s=[float(v) for v in servo.commanded_ft_s],
        velocity_ft_s=[float(v) for v in servo.velocity_ft_s],
        speed_ft_s=float(np.linalg.norm(servo.velocity_ft_s)),
        gripper_deg_s=math.degrees(servo.gripper_rad_s),
        start_ft=start,
        tcp_ft=tcp,
        travelled_ft=servo.travelled_ft,
        messages=servo.messages,
        held=servo.held,
        ended=servo.ended,
        duration_s=None if servo.ended_s is None else servo.ended_s - servo.started_s,
    )


def drive_out(state: ControllerState) -> DriveOut | None:
    """`DriveOut` of a state's drive report (None before the drives' first report)."""
    drive = state.drive
    if drive is None:
        return None
    if drive.link is not None:
        status = "link lost"
    elif drive.faults:
        status = "faulted"
    elif drive.stopped_why:
        status = "stopped by the drives"
    elif not drive.enabled:
        status = "disabled"
    else:
        status = "ok"
    return DriveOut(
        kind="opcua" if drive.kind == "opcua" else "sim",
        status=status,  # type: ignore[arg-type]
        link="up" if drive.link is None else f"lost: {drive.link}",
        round_trip_ms=None if drive.round_trip_s is None else drive.round_trip_s * 1e3,
        enabled=drive.enabled,
        brakes=drive.brakes,
        counter=drive.counter,
        clock_s=drive.clock_s,
        faults=dict(drive.faults),
        stopped_why=drive.stopped_why or None,
        following_error_deg=np.degrees(drive.following_error_rad).tolist(),
    )


JSON_SLICE_ROWS = 2000
"""Rows of an array written to JSON per call (about 2 ms each for 20 angles a row)."""


def _json_rows(values: np.ndarray) -> str:
    """A 1-D or 2-D float array as JSON, non-finite values as null, in slices (each slice
    one short call: a long one would hold the interpreter, and the e-stop, behind it).
    orjson writes numpy arrays directly, about 16 times faster than `json`."""
    parts = []
    for start in range(0, len(values), JSON_SLICE_ROWS):
        chunk = np.ascontiguousarray(values[start : start + JSON_SLICE_ROWS])
        parts.append(orjson.dumps(chunk, option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].decode())
    return "[" + ",".join(part for part in parts if part) + "]"


def ik_json(result: IKResult, *, include_raw: bool) -> bytes:
    """The `IKOut` answer to an IK query, written straight from the solver's arrays."""
    fields = {
        "angles_deg": _json_rows(np.degrees(np.asarray(result.q, dtype=float))),
        "raw_angles_deg": (
            _json_rows(np.degrees(np.asarray(result.raw_q, dtype=float))) if include_raw else "null"
        ),
        "error_ft": _json_rows(np.asarray(result.error_ft, dtype=float)),
        "ok": json.dumps(np.asarray(result.ok, dtype=bool).tolist()),
        "reason": json.dumps([str(r) for r in result.reason]),
        "nearest_ft": _json_rows(np.asarray(result.nearest_ft, dtype=float)),
        "partial": json.dumps(np.asarray(result.partial, dtype=bool).tolist()),
        "extrapolated": json.dumps(np.asarray(result.extrapolated, dtype=bool).tolist()),
        "hull_distance_ft": _json_rows(np.asarray(result.hull_distance_ft, dtype=float)),
    }
    return ("{" + ",".join(f'"{key}":{value}' for key, value in fields.items()) + "}").encode()


def _spread(values_s: np.ndarray) -> SpreadOut:
    if values_s.size == 0:
        return SpreadOut(p50=None, p99=None, max=None)
    p50, p99 = np.percentile(values_s * 1e3, [50, 99])
    return SpreadOut(p50=float(p50), p99=float(p99), max=float(values_s.max() * 1e3))


def timing_out(station: Station, since_tick: int, *, samples: bool = False) -> TimingOut:
    """Percentiles of the controller's recent tick periods and computing times (ms)."""
    timing = station.controller.timing(since_tick)
    dt = 1.0 / station.settings.rate_hz
    late_s = station.settings.late_tick_ms / 1e3
    periods = timing.periods_s
    return TimingOut(
        since_tick=since_tick,
        ticks=int(timing.ticks.size),
        first_tick=int(timing.ticks[0]) if timing.ticks.size else None,
        last_tick=int(timing.ticks[-1]) if timing.ticks.size else None,
        nominal_period_ms=dt * 1e3,
        late_tick_ms=station.settings.late_tick_ms,
        period_ms=_spread(periods),
        duration_ms=_spread(timing.durations_s),
        late_ticks=int((periods > late_s).sum()),
        missed_ticks=int(np.maximum(np.round(periods / dt) - 1, 0).sum()),
        periods_ms=(periods * 1e3).tolist() if samples else None,
        durations_ms=(timing.durations_s * 1e3).tolist() if samples else None,
    )


def joints_out(
    names: Sequence[str],
    lower: np.ndarray,
    upper: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
) -> list[JointOut]:
    """Joint limits (rad, rad/s, rad/s²) -> degrees."""
    return [
        JointOut(
            name=name,
            lower_deg=math.degrees(lo),
            upper_deg=math.degrees(hi),
            velocity_limit_deg_s=math.degrees(v),
            acceleration_limit_deg_s2=math.degrees(a),
        )
        for name, lo, hi, v, a in zip(names, lower, upper, velocity, acceleration, strict=True)
    ]


def plan_out(preview: PlanPreview) -> PlanOut:
    """A robotic target's preview in feet and degrees (`EmmaError` when the path has no
    finite figures: a preview never shows a number that is not one)."""
    figures = [preview.length_ft, preview.distance_ft, preview.duration_s]
    arrays = [preview.path_ft, preview.joint_min, preview.joint_max, preview.end_ft]
    if not (all(math.isfinite(v) for v in figures) and all(np.isfinite(a).all() for a in arrays)):
        raise EmmaError(
            "no preview of this target: its path passes where the table gives no arm "
            "configuration; choose a target in the workspace (POST /ik gives the nearest)"
        )
    target, end = point_out(preview.target_ft), point_out(preview.end_ft)
    assert target is not None and end is not None
    return PlanOut(
        target_ft=target,
        end_ft=end,
        reaches_target=preview.reaches_target,
        path_ft=np.round(preview.path_ft, 4).tolist(),
        length_ft=preview.length_ft,
        distance_ft=preview.distance_ft,
        duration_s=preview.duration_s,
        joints=[
            JointMotionOut(
                name=name,
                start_deg=math.degrees(start),
                min_deg=math.degrees(low),
                max_deg=math.degrees(high),
            )
            for name, start, low, high in zip(
                INDEPENDENT_JOINT_NAMES,
                preview.joint_start,
                preview.joint_min,
                preview.joint_max,
                strict=True,
            )
        ],
        largest_joint=preview.largest_joint,
        largest_motion_deg=math.degrees(preview.largest_motion_rad),
    )
