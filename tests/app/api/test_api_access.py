"""Roles on every REST route, sign-in by form and by token, the Host and Origin rules, and
the audit trail of what was done (a fake-clock station, TestClient)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from _station_helpers import SMALL_JOB, assert_problem, signed_in_client
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.station import Station

COMMANDS = [
    ("PUT", "/api/v1/mode", {"mode": "teleop"}, "motion"),
    ("PUT", "/api/v1/target", {"x_ft": 25.0, "y_ft": 0.0, "z_ft": 10.0}, "motion"),
    ("PUT", "/api/v1/joints", {"angles_deg": {"stage1_pitch": 10.0}}, "motion"),
    ("PUT", "/api/v1/speed", {"speed_scale": 0.5}, "motion"),
    ("POST", "/api/v1/reset", None, "reset"),
    ("PUT", "/api/v1/controller/table", {"name": "spare"}, "tables"),
    ("POST", "/api/v1/training-jobs", {"name": "roles", **SMALL_JOB}, "training"),
]
READS = [
    "/api/v1/robot",
    "/api/v1/state",
    "/api/v1/controller/timing",
    "/api/v1/tables",
    "/api/v1/tables/default",
    "/api/v1/controller/table",
    "/api/v1/training-jobs",
    "/api/v1/ik",
]
LEAST = {"motion": "operator", "reset": "operator", "tables": "engineer", "training": "engineer"}
PASSWORD = "correct horse battery"


@pytest.fixture
def stranger(station: Station) -> Iterator[TestClient]:
    # A browser: it names its page's origin on every change it sends.
    with TestClient(create_app(station), headers={"origin": "http://testserver"}) as client:
        yield client


@pytest.mark.parametrize(("method", "path", "body", "action"), COMMANDS)
def test_commands_need_a_sign_in_and_the_role(
    station: Station, stranger: TestClient, method: str, path: str, body: object, action: str
) -> None:
    problem = assert_problem(stranger.request(method, path, json=body), 401, "sign in first")
    assert problem["type"] == "urn:emma:problem:sign-in-required"
    with signed_in_client(station, "viewer") as viewer:
        response = viewer.request(method, path, json=body)
        problem = assert_problem(response, 403, f"needs the role {LEAST[action]} or higher")
        assert "viewer1 is viewer" in problem["detail"]
    least = LEAST[action]
    with signed_in_client(station, least) as allowed:
        response = allowed.request(method, path, json=body)
        assert response.status_code not in (401, 403), response.text


@pytest.mark.parametrize("path", READS)
def test_reads_need_a_sign_in(station: Station, stranger: TestClient, path: str) -> None:
    method = "POST" if path.endswith("/ik") else "GET"
    body = {"points_ft": [[25.0, 0.0, 10.0]]} if method == "POST" else None
    assert_problem(stranger.request(method, path, json=body), 401)
    with signed_in_client(station, "viewer") as viewer:
        assert viewer.request(method, path, json=body).status_code == 200


def test_anyone_may_estop_and_ask_for_health(station: Station, stranger: TestClient) -> None:
    assert stranger.get("/api/v1/health").status_code == 200
    response = stranger.post("/api/v1/estop")
    assert response.status_code == 200
    station.controller.run_ticks(1)
    assert station.controller.state.estopped
    assert any("someone not signed in" in r for r in station.controller.state.stop_reasons)
    station.audit.flush()
    (record,) = station.audit.query(kind="estop")
    assert record.user is None and record.outcome == "accepted" and record.source == "rest"


def test_me_says_who_and_what_they_may_do(station: Station, stranger: TestClient) -> None:
    assert stranger.get("/api/v1/me").json() == {
        "user": None,
        "role": None,
        "via": "anonymous",
        "allowed": ["estop"],
    }
    with signed_in_client(station, "operator", name="ana") as ana:
        me = ana.get("/api/v1/me").json()
        assert (me["user"], me["role"], me["via"]) == ("ana", "operator", "token")
        assert "motion" in me["allowed"] and "training" not in me["allowed"]


def test_a_password_sign_in_sets_a_strict_cookie_and_sign_out_ends_it(
    station: Station, stranger: TestClient
) -> None:
    station.access.add_user("ana", "operator", PASSWORD)
    wrong = stranger.post("/login", data={"user": "ana", "password": "nope nope nope"})
    assert wrong.status_code == 401 and "Wrong user name or password" in wrong.text
    response = stranger.post(
        "/login", data={"user": "ana", "password": PASSWORD, "next": "/station"},
        follow_redirects=False,
    )  # fmt: skip
    assert response.status_code == 303 and response.headers["location"] == "/station"
    cookie = response.headers["set-cookie"]
    for flag in ("HttpOnly", "SameSite=Strict", "Path=/", "Max-Age="):
        assert flag in cookie
    assert "Secure" not in cookie  # plain HTTP on loopback
    assert stranger.get("/api/v1/me").json()["user"] == "ana"
    assert stranger.put("/api/v1/mode", json={"mode": "teleop"}).status_code == 200
    stranger.post("/logout", follow_redirects=False)
    assert stranger.get("/api/v1/me").json()["user"] is None
    # No open redirect: only this station's paths.
    station.access.add_user("bob", "viewer", PASSWORD)
    response = stranger.post(
        "/login", data={"user": "bob", "password": PASSWORD, "next": "//evil.example/"},
        follow_redirects=False,
    )  # fmt: skip
    assert response.headers["location"] == "/"
    station.audit.flush()
    kinds = [(r.kind, r.outcome, r.user) for r in station.audit.query(newest_first=False)]
    assert kinds[:4] == [
        ("sign-in", "refused", None),
        ("sign-in", "accepted", "ana"),
        ("mode", "accepted", "ana"),
        ("sign-out", "accepted", "ana"),
    ]


def test_the_printed_login_url_works_once(station: Station, stranger: TestClient) -> None:
    ticket = station.gate.login_ticket()
    response = stranger.get(f"/login?ticket={ticket}", follow_redirects=False)
    assert response.status_code == 303 and response.headers["location"] == "/"
    assert stranger.get("/api/v1/me").json()["role"] == "admin"
    with TestClient(create_app(station)) as other:
        again = other.get(f"/login?ticket={ticket}", follow_redirects=False)
        assert again.status_code == 401 and "used already" in again.text
        assert other.get("/api/v1/me").json()["user"] is None


def test_a_foreign_host_is_refused_before_any_route(stranger: TestClient) -> None:
    for path in ("/api/v1/health", "/api/v1/estop", "/login"):
        response = stranger.get(path, headers={"host": "evil.example"})
        assert_problem(response, 403, "not one this station answers to")


def test_a_cross_site_request_changes_nothing_but_a_stop_goes_through(
    station: Station,
) -> None:
    station.access.add_user("ana", "operator", PASSWORD)
    with TestClient(create_app(station)) as browser:
        browser.post("/login", data={"user": "ana", "password": PASSWORD})
        station.controller.estop("test")
        station.controller.run_ticks(60)
        evil = {"origin": "http://evil.example"}
        refused = browser.post("/api/v1/reset", headers=evil)
        assert_problem(refused, 403, "another site")
        station.controller.run_ticks(1)
        assert station.controller.state.estopped  # still latched
        same_site = {"origin": "http://testserver"}
        assert browser.post("/api/v1/reset", headers=same_site).status_code == 200
        assert browser.post("/api/v1/estop", headers=evil).status_code == 200
        assert browser.get("/api/v1/state", headers=evil).status_code == 200  # a read
        # The session cookie without any Origin (not from this station's pages): refused.
        station.controller.estop("test")
        station.controller.run_ticks(60)
        assert_problem(browser.post("/api/v1/reset"), 403, "this station's own pages")
        assert (
            browser.post("/api/v1/reset", headers={"sec-fetch-site": "same-origin"}).status_code
            == 200
        )
        assert browser.get("/api/v1/state").status_code == 200  # a read needs none


def test_an_operators_work_is_recorded_and_readable_by_an_engineer(station: Station) -> None:
    with signed_in_client(station, "operator", name="ana") as ana:
        ana.put("/api/v1/mode", json={"mode": "teleop"})
        station.controller.run_ticks(1)
        ana.put("/api/v1/joints", json={"angles_deg": {"stage1_pitch": 12.5}})
        ana.put("/api/v1/joints", json={"angles_deg": {"stage1_pitch": 99.0}})  # refused
        assert_problem(ana.get("/api/v1/audit"), 403)
    with signed_in_client(station, "engineer", name="eve") as eve:
        records = eve.get("/api/v1/audit", params={"user": "ana"}).json()["records"]
        assert [(r["kind"], r["outcome"]) for r in records] == [
            ("joints", "refused"),
            ("joints", "accepted"),
            ("mode", "accepted"),
        ]
        assert records[0]["reason"].startswith("stage1_pitch = 99.0 deg is outside")
        assert records[1]["params"]["angles_deg"] == {"stage1_pitch": 12.5}
        # Written ahead: the request was stored before the command ran.
        request = records[1]["params"]["request"]
        ahead = eve.get("/api/v1/audit", params={"user": "ana", "requests": True}).json()
        assert next(r for r in ahead["records"] if r["seq"] == request)["outcome"] == "requested"
        assert records[1]["client"].startswith("token-") and records[1]["source"] == "rest"
        csv = eve.get("/api/v1/audit", params={"format": "csv", "kind": "mode"})
        assert csv.headers["content-type"].startswith("text/csv")
        assert csv.text.splitlines()[1].split(",")[2] == "ana"
    assert station.audit.verify().ok
