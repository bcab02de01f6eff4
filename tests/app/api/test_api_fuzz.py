"""Whatever a client sends, the answer is never a 500: bad input gets a 4xx problem."""

from __future__ import annotations

import json
from typing import Any

from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.station import Station

ROUTES = [
    ("PUT", "/api/v1/mode"),
    ("PUT", "/api/v1/target"),
    ("PUT", "/api/v1/joints"),
    ("PUT", "/api/v1/speed"),
    ("POST", "/api/v1/ik"),
    ("PUT", "/api/v1/controller/table"),
    ("POST", "/api/v1/training-jobs"),
]

KEYS = st.sampled_from(
    ["mode", "x_ft", "y_ft", "z_ft", "angles_deg", "speed_scale", "points_ft", "refine",
     "name", "grid", "kind", "spacing_ft", "settings", "seed", "profile", "stage1_pitch"]
)  # fmt: skip
SCALARS = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
    | st.sampled_from(["teleop", "../etc", "default", "plane", "dome", "NaN"])
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(KEYS | st.text(max_size=5), inner, max_size=4)
    ),
    max_leaves=12,
)
MALFORMED = ["", "null", "[", "{}", '{"a": }', "\x00\xff", "1e999", '"text"', "[[[[[[[]]]]]]]"]


def _send(client: TestClient, method: str, path: str, body: Any) -> Any:
    # allow_nan: the client may send NaN and Infinity tokens, which JSON parsers accept.
    raw = json.dumps(body, allow_nan=True)
    return client.request(method, path, content=raw, headers={"content-type": "application/json"})


def test_random_bodies_never_fail_the_server(client: TestClient, station: Station) -> None:
    @settings(
        max_examples=200,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )
    @given(route=st.sampled_from(ROUTES), body=VALUES)
    def check(route: tuple[str, str], body: Any) -> None:
        method, path = route
        response = _send(client, method, path, body)
        assert response.status_code < 500, response.text
        if response.status_code >= 400:
            assert response.headers["content-type"] == "application/problem+json"
            assert response.json()["detail"]

    check()
    for record in station.jobs.records():
        if not record.finished:
            station.jobs.cancel(record.id)


def test_malformed_bodies_are_problems(client: TestClient) -> None:
    for method, path in ROUTES:
        for raw in MALFORMED:
            response = client.request(
                method, path, content=raw.encode(), headers={"content-type": "application/json"}
            )
            assert 400 <= response.status_code < 500, (path, raw, response.text)
            assert response.headers["content-type"] == "application/problem+json"
