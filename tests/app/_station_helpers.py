"""Helpers shared by the station tests (imported by name: pytest puts this folder on the path).

Small job specs, a free port, the check that an answer is an RFC 9457 problem, and
signed-in clients.
"""

from __future__ import annotations

import socket
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fastapi.testclient import TestClient

    from app.station import Station

PROBLEM = "application/problem+json"

# A small, fast job: 4 x 5 nodes, few co-evolution passes (about 2 s of training).
SMALL_JOB: dict[str, Any] = {
    "grid": {"kind": "plane", "x_range_ft": [15, 36], "z_range_ft": [1, 29], "spacing_ft": 7},
    "settings": {"coevolution_passes": 10},
}
# Big enough to still be running when a test cancels it (80 nodes, default settings).
LONG_JOB: dict[str, Any] = {"grid": {"kind": "plane", "spacing_ft": 3}}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def assert_problem(response: Any, status: int, *words: str) -> dict[str, Any]:
    """`response` is a problem details answer of `status` whose detail holds `words`."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM
    body = response.json()
    assert body["status"] == status
    assert body["type"].startswith("urn:emma:problem:")
    for word in words:
        assert word in body["detail"], body["detail"]
    return dict(body)


def token_for(station: Station, name: str, role: str) -> str:
    """A bearer token of a new user `name` with `role` (no password)."""
    station.access.add_user(name, role, None)
    return station.access.create_token(name, label="tests")


def signed_in_client(station: Station, role: str = "admin", name: str | None = None) -> TestClient:
    """A TestClient of `station`'s app with a bearer token of a new user of `role`."""
    from fastapi.testclient import TestClient

    from app.api.main import create_app

    token = token_for(station, name or f"{role}1", role)
    return TestClient(create_app(station), headers={"Authorization": f"Bearer {token}"})
