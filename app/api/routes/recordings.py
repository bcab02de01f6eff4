"""The flight recorder's files: the list, and one downloaded (engineer)."""

from __future__ import annotations

import os
from typing import Any

from fastapi import APIRouter
from fastapi.responses import FileResponse
from starlette.types import Receive, Scope, Send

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
    # Here, not at the top: reading recordings imports the recording's scene (its meshes).
    from app.recorder.read import summaries

    files = [
        RecordingOut(**f._asdict(), url=recording_url(f.name))
        for f in summaries(station.settings.recordings_dir)
    ]
    return RecordingListOut(
        files=files,
        total_bytes=sum(f.bytes for f in files),
        cap_bytes=station.settings.recording_max_bytes,
    )


# `{name:path}` so that a name with a slash reaches the name check (422), not a 404.
@router.get(
    "/recordings/{name:path}",
    summary="Download a recording (MCAP; engineer)",
    response_class=FileResponse,
    responses={
        200: {
            "content": {MCAP_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}}},
            "description": "The file as it is now (the one being written: as far as written).",
        },
        **problem_responses(404, 422),
    },
)
def download_recording(path: RecordingDep) -> FileResponse:
    return FileAsOfNow(
        path,
        media_type=MCAP_MEDIA_TYPE,
        filename=path.name,
        stat_result=path.stat(),
        headers={"Cache-Control": "no-cache"},
    )


class FileAsOfNow(FileResponse):
    """A file streamed as it was when the request came: its size then, and no more.

    The recorder's current file grows while it is sent; a plain `FileResponse` reads to
    its end and so would send more than its `Content-Length`, which breaks the answer. A
    range request is served from that size too. (The server's `pathsend`, which sends the
    file whole, is not used.)
    """

    stat_result: os.stat_result

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        extensions = {
            k: v for k, v in scope.get("extensions", {}).items() if k != "http.response.pathsend"
        }
        await super().__call__({**scope, "extensions": extensions}, receive, send)

    async def _handle_simple(self, send: Send, send_header_only: bool, file: Any) -> None:
        if send_header_only or file is None:
            await super()._handle_simple(send, send_header_only, file)
            return
        await send({"type": "http.response.start", "status": self.status_code,
                    "headers": self.raw_headers})  # fmt: skip
        left = self.stat_result.st_size
        while True:
            chunk = await file.read(min(self.chunk_size, left))
            left -= len(chunk)
            more = bool(chunk) and left > 0
            await send({"type": "http.response.body", "body": chunk, "more_body": more})
            if not more:
                return
