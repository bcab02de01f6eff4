"""Training jobs, the long-running-operation pattern: 202 + Location, status, events, cancel."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response, status
from fastapi.sse import EventSourceResponse, ServerSentEvent

from app.api.convert import job_out, job_url
from app.api.deps import Actor, JobDep, StationDep, Watch
from app.api.feed import STREAM_POLL_S
from app.api.problems import problem_responses
from app.api.schemas.requests import TrainingJobIn
from app.api.schemas.responses import TrainingJobListOut, TrainingJobOut
from app.jobs import JobRecord

router = APIRouter(
    prefix="/training-jobs",
    tags=["training jobs"],
    dependencies=[Watch],
    responses=problem_responses(401, 403),
)

StatusFilter = Literal["queued", "running", "succeeded", "failed", "cancelled", "interrupted"]


@router.post(
    "",
    status_code=status.HTTP_202_ACCEPTED,
    summary="Start training a table (engineer; queued when every slot is busy)",
    responses={
        202: {
            "description": "Accepted: the job, queued or running.",
            "headers": {
                "Location": {
                    "description": "The job's URL.",
                    "schema": {"type": "string", "format": "uri-reference"},
                }
            },
        },
        **problem_responses(404, 409, 422),
    },
)
def create_job(
    station: StationDep, actor: Actor, body: TrainingJobIn, response: Response
) -> TrainingJobOut:
    spec = body.to_spec()
    record = station.command(
        actor, "rest", "training", "training", spec, lambda: station.jobs.submit(spec)
    )
    response.headers["Location"] = job_url(record.id)
    return job_out(record)


@router.get("", summary="List training jobs, newest first")
def list_jobs(
    station: StationDep,
    status: Annotated[StatusFilter | None, Query()] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> TrainingJobListOut:
    return TrainingJobListOut(
        jobs=[job_out(r) for r in station.jobs.records(status=status, limit=limit)]
    )


@router.get("/{job_id}", summary="A training job", responses=problem_responses(404))
def get_job(job: JobDep) -> TrainingJobOut:
    return job_out(job)


@router.post(
    "/{job_id}/cancel",
    summary="Cancel a queued or running job (engineer)",
    status_code=status.HTTP_202_ACCEPTED,
    responses={
        200: {
            "model": TrainingJobOut,
            "description": "Cancelled already (a queued job at once, or a job cancelled before).",
        },
        202: {"description": "Accepted: the worker stops at its next progress report."},
        **problem_responses(404, 409),
    },
)
def cancel_job(
    station: StationDep, actor: Actor, job: JobDep, response: Response
) -> TrainingJobOut:
    record = station.command(
        actor, "rest", "cancel", "training", {"job": job.id}, lambda: station.jobs.cancel(job.id)
    )
    if record.status == "cancelled":
        response.status_code = status.HTTP_200_OK
    return job_out(record)


@router.get(
    "/{job_id}/events",
    summary="Server-sent events: the job at every change, until it finishes",
    response_class=EventSourceResponse,
    responses=problem_responses(404),
)
async def job_events(station: StationDep, job: JobDep) -> AsyncIterator[ServerSentEvent]:
    """Events `status` (the status changed) and `progress`, each with the whole job as data.

    The first event is the job as it is now; the stream ends after the job finishes.
    """
    loop = asyncio.get_running_loop()
    changes: asyncio.Queue[JobRecord] = asyncio.Queue()

    def on_change(record: JobRecord) -> None:
        if record.id == job.id:
            loop.call_soon_threadsafe(changes.put_nowait, record)

    unsubscribe = station.jobs.subscribe(on_change)
    try:
        current = station.jobs.get(job.id)
        count = 0
        yield ServerSentEvent(data=job_out(current), event="status", id=str(count))
        while not current.finished:
            try:
                record = await asyncio.wait_for(changes.get(), timeout=STREAM_POLL_S)
            except TimeoutError:
                if station.closing.is_set():
                    return  # the server shuts down: end the stream instead of being cut
                continue
            event = "progress" if record.status == current.status else "status"
            current = record
            count += 1
            yield ServerSentEvent(data=job_out(record), event=event, id=str(count))
    finally:
        unsubscribe()
