"""The flight recorder's files: the list, and one downloaded (engineer)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import BinaryIO

from fastapi import APIRouter
from fastapi.responses import StreamingResponse

from app.api.convert import API_PREFIX
from app.api.deps import RecordingDep, StationDep, allow
from app.api.problems import problem_responses
from app.api.schemas.responses import RecordingListOut, RecordingOut

router = APIRouter(
    tags=["recordings"], dependencies=[allow("recordings")], responses=problem_responses(401, 403)
)

MCAP_MEDIA_TYPE = "application/octet-stream"


def recording_url(name: str) -> str:
    return f"{API_PREFIX}/recordings/{name}"


@router.get("/recordings", summary="The flight recordings, oldest first (engineer)")
def list_recordings(station: StationDep) -> RecordingListOut:
    # In a worker (the plot lane), as the UI's folder does: summing up the file being
    # written reads it through, which is no work for the web tier's threads.
    from app.pool import tasks

    found = station.work("plot", tasks.recording_summaries, station.settings.recordings_dir)
    files = [RecordingOut(**f._asdict(), url=recording_url(f.name)) for f in found]
    return RecordingListOut(
        files=files,
        total_bytes=sum(f.bytes for f in files),
        cap_bytes=station.settings.recording_max_bytes,
    )


# `{name:path}` so that a name with a slash reaches the name check (422), not a 404.
@router.get(
    "/recordings/{name:path}",
    summary="Download a recording (MCAP; engineer)",
    response_class=StreamingResponse,
    responses={
        200: {
            "content": {MCAP_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}}},
            "description": "The file as it is now (the one being written: as far as written).",
        },
        **problem_responses(404, 422),
    },
)
def download_recording(path: RecordingDep) -> StreamingResponse:
    # The recorder's current file grows while it is sent: the answer is the file as it
    # was when the request came (its size then, and no more), from a handle opened now
    # (a file removed meanwhile to keep under the cap is still sent whole).
    stream = path.open("rb")
    size = os.fstat(stream.fileno()).st_size
    return StreamingResponse(
        _chunks(stream, size),
        media_type=MCAP_MEDIA_TYPE,
        headers={
            "Content-Length": str(size),
            "Content-Disposition": f'attachment; filename="{path.name}"',
            "Cache-Control": "no-cache",
        },
    )


def _chunks(stream: BinaryIO, size: int, chunk_bytes: int = 1 << 20) -> Iterator[bytes]:
    with stream:
        left = size
        while left > 0:
            chunk = stream.read(min(chunk_bytes, left))
            if not chunk:
                return
            left -= len(chunk)
            yield chunk
