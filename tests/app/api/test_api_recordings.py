"""The flight recordings over REST (engineer): the list with the folder's total and cap, a
file downloaded byte for byte (the one being written as far as it was written), and names
that are not a recording's refused before any file is touched."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import anyio
import pytest
from _station_helpers import assert_problem, signed_in_client
from fastapi.testclient import TestClient

from app.api.routes.recordings import download_recording
from app.recorder.channels import CHANNELS, LOG
from app.recorder.files import NAME_PATTERN, RecordingFiles, recordings
from app.recorder.read import about
from app.station import Station

T0_NS = 1_800_000_000 * 10**9


def _record(folder: Path, times_s: range, *, close: bool = True) -> Path:
    """A recording of log messages at `times_s` (s after T0), closed or left open."""
    files = RecordingFiles(
        folder, CHANNELS, max_bytes=10**9, file_bytes=10**8, file_seconds=3600.0,
        chunk_bytes=1_000,
    )  # fmt: skip
    for t in times_s:
        files.write(LOG, T0_NS + t * 10**9, f"message at {t} s ".encode() * 10)
    assert files.path is not None
    if close:
        files.close()
    return files.path


@pytest.fixture
def folder(station: Station) -> Path:
    """The station's recordings: a file closed cleanly, then one cut short."""
    folder = station.settings.recordings_dir
    _record(folder, range(0, 30))
    _record(folder, range(40, 90), close=False)
    assert len(recordings(folder)) == 2
    return folder


@pytest.fixture
def engineer(station: Station) -> Any:
    with signed_in_client(station, "engineer") as client:
        yield client


def test_an_engineer_lists_the_recordings_and_the_cap(
    engineer: TestClient, folder: Path, station: Station
) -> None:
    response = engineer.get("/api/v1/recordings")
    assert response.status_code == 200, response.text
    body = response.json()
    whole, short = (about(p) for p in recordings(folder))
    assert [f["name"] for f in body["files"]] == [whole.name, short.name]
    first, second = body["files"]
    assert first["bytes"] == whole.bytes and first["messages"] == 30 and first["states"] == 0
    assert first["start"].startswith("2027-01-15T08:00:00") and first["complete"] is True
    assert first["url"] == f"/api/v1/recordings/{whole.name}"
    assert second["complete"] is False and 0 < second["messages"] < 50
    assert body["total_bytes"] == whole.bytes + short.bytes
    assert body["cap_bytes"] == round(station.settings.recording_max_gb * 1e9)


def test_an_engineer_downloads_a_recording_byte_for_byte(
    engineer: TestClient, folder: Path
) -> None:
    for path in recordings(folder):
        response = engineer.get(f"/api/v1/recordings/{path.name}")
        assert response.status_code == 200, response.text
        assert response.content == path.read_bytes()
        assert response.headers["content-type"] == "application/octet-stream"
        assert response.headers["content-disposition"] == f'attachment; filename="{path.name}"'
        assert response.headers["content-length"] == str(path.stat().st_size)


def test_the_file_being_written_is_sent_as_far_as_it_was_written(tmp_path: Path) -> None:
    path = tmp_path / "emma-20270115T080000.000Z.mcap"
    path.write_bytes(b"x" * 200_000)
    response = download_recording(path)
    with path.open("ab") as growing:
        growing.write(b"y" * 1000)  # the recorder writes on meanwhile
    sent: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        await anyio.sleep_forever()
        return {}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    scope = {"type": "http", "method": "GET", "headers": [], "asgi": {"spec_version": "2.4"}}
    anyio.run(response, scope, receive, send)
    headers = dict(sent[0]["headers"])
    body = b"".join(m["body"] for m in sent[1:])
    assert headers[b"content-length"] == b"200000" and body == b"x" * 200_000
    assert sent[-1]["more_body"] is False


@pytest.mark.parametrize("role", ["viewer", "operator"])
def test_below_an_engineer_the_recordings_are_refused(
    station: Station, folder: Path, role: str
) -> None:
    name = recordings(folder)[0].name
    with signed_in_client(station, role) as client:
        for path in ("/api/v1/recordings", f"/api/v1/recordings/{name}"):
            problem = assert_problem(client.get(path), 403, "needs the role engineer or higher")
            assert "reading the flight recordings" in problem["detail"]


def test_without_a_sign_in_the_recordings_are_refused(station: Station, folder: Path) -> None:
    with TestClient(station_app(station)) as stranger:
        assert_problem(stranger.get("/api/v1/recordings"), 401, "sign in first")


def station_app(station: Station) -> Any:
    from app.api.main import create_app

    return create_app(station)


@pytest.mark.parametrize(
    "name",
    [
        "notes.txt",
        "emma-2027.mcap",
        "%2E%2E",
        "..%2Fstation.sqlite3",
        "%2E%2E%2F%2E%2E%2Fetc%2Fpasswd",
        "emma-20270115T080000.000Z.mcap%2F..%2F..%2Fstation.sqlite3",
        "%2Fetc%2Fpasswd",
        "emma-20270115T080000.000Z.mcap%00",
        "x" * 300,
    ],
)
def test_a_name_that_is_not_a_recordings_is_refused(
    engineer: TestClient, folder: Path, name: str
) -> None:
    response = engineer.get(f"/api/v1/recordings/{name}")
    problem = assert_problem(response, 422, "is not a recording's name", NAME_PATTERN)
    assert problem["type"] == "urn:emma:problem:invalid-recording-name"


def test_a_recording_that_is_not_there_is_404(engineer: TestClient, folder: Path) -> None:
    name = "emma-20000101T000000.000Z.mcap"
    assert re.fullmatch(NAME_PATTERN, name)
    problem = assert_problem(engineer.get(f"/api/v1/recordings/{name}"), 404, name)
    assert problem["type"] == "urn:emma:problem:unknown-recording"


def test_a_station_that_never_recorded_lists_nothing(engineer: TestClient) -> None:
    body = engineer.get("/api/v1/recordings").json()
    assert body["files"] == [] and body["total_bytes"] == 0 and body["cap_bytes"] > 0


def test_the_description_has_both_routes_and_their_answers(client: TestClient) -> None:
    paths = client.get("/openapi.json").json()["paths"]
    listing = paths["/api/v1/recordings"]["get"]
    download = paths["/api/v1/recordings/{name}"]["get"]
    assert {"200", "401", "403", "422"} <= set(listing["responses"])
    assert {"200", "401", "403", "404", "422"} <= set(download["responses"])
    assert "503" not in listing["responses"] and "503" not in download["responses"]
    assert list(download["responses"]["200"]["content"]) == ["application/octet-stream"]
    (name,) = download["parameters"]
    assert name["schema"]["pattern"] == NAME_PATTERN
    link = listing["responses"]["200"]["links"]["recording"]
    assert link["operationId"] == download["operationId"]
