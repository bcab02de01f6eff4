"""The station's one door, through real clients against `emma serve`: raw websockets and
HTTP with foreign Origins, wrong Hosts and no credentials, and TLS."""

from __future__ import annotations

import itertools
import ssl
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import viser
import websockets.sync.client
from _station_helpers import Serve, start_serve
from websockets.exceptions import InvalidStatus

PASSWORD = "correct horse battery"
PROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def serve(tmp_path_factory: pytest.TempPathFactory, committed_tables: Path) -> Iterator[Serve]:
    # Recording on: the client's test downloads the file the recorder is writing.
    serve = start_serve(tmp_path_factory.mktemp("gate") / "data", committed_tables, record=True)
    yield serve
    serve.process.terminate()
    serve.process.wait(30)
    serve.http.close()


def session_cookie(serve: Serve, role: str = "operator") -> str:
    """Sign a new user of `role` in with a password; the `emma_session=...` pair."""
    from app.access.store import AccessStore

    name = f"ws-{role}-{len(serve.http.headers)}"
    store = AccessStore(serve.data / "station.sqlite3")
    if store.user(name) is None:
        store.add_user(name, role, PASSWORD)
    store.close()
    response = httpx.post(
        serve.api + "/login",
        data={"user": name, "password": PASSWORD},
        headers={"accept": "application/json"},
    )
    assert response.status_code == 200, response.text
    return response.headers["set-cookie"].split(";")[0]


def ws_url(serve: Serve) -> str:
    return serve.api.replace("http://", "ws://") + "/"


def first_message(serve: Serve, **headers: str) -> bytes | str:
    origin = headers.pop("origin", None)
    with websockets.sync.client.connect(
        ws_url(serve),
        subprotocols=[PROTOCOL],  # type: ignore[list-item]
        additional_headers=headers,
        origin=origin,  # type: ignore[arg-type]
        open_timeout=10,
    ) as socket:
        return socket.recv(timeout=10)


def test_a_raw_websocket_without_a_session_gets_no_scene(serve: Serve) -> None:
    for headers in ({"origin": "http://evil.example"}, {}):
        with pytest.raises(InvalidStatus) as refused:
            first_message(serve, **headers)
        assert refused.value.response.status_code == 403


def test_a_session_from_another_site_gets_no_scene(serve: Serve) -> None:
    cookie = session_cookie(serve)
    with pytest.raises(InvalidStatus) as refused:
        first_message(serve, cookie=cookie, origin="http://evil.example")
    assert refused.value.response.status_code == 403


def test_a_signed_in_browser_gets_the_scene(serve: Serve) -> None:
    cookie = session_cookie(serve, "viewer")
    message = first_message(serve, cookie=cookie, origin=serve.api)
    assert isinstance(message, bytes) and message  # viser's msgpack frames


def test_a_wrong_host_is_refused_for_pages_api_and_websocket(serve: Serve) -> None:
    for path in ("/", "/login", "/api/v1/health", "/api/v1/estop"):
        response = httpx.get(serve.api + path, headers={"host": "rebind.example"})
        assert response.status_code == 403, path
        assert "not one this station answers to" in response.json()["detail"]
    with pytest.raises(InvalidStatus):
        first_message(serve, cookie=session_cookie(serve), host="rebind.example")


def test_a_cross_site_reset_leaves_the_estop_latched(serve: Serve) -> None:
    cookie = session_cookie(serve)
    assert httpx.post(serve.api + "/api/v1/estop").status_code == 200
    headers = {"cookie": cookie, "origin": "http://evil.example"}
    refused = httpx.post(serve.api + "/api/v1/reset", headers=headers)
    assert refused.status_code == 403 and "another site" in refused.json()["detail"]
    assert serve.state()["estop"]
    # Without a credential (a keyless station's old hole): a sign-in is needed.
    assert httpx.post(serve.api + "/api/v1/reset").status_code == 401
    assert serve.state()["estop"]


def test_tls_serves_https_with_secure_cookies(tmp_path: Path, committed_tables: Path) -> None:
    trustme = pytest.importorskip("trustme")
    authority = trustme.CA()
    certificate = authority.issue_cert("127.0.0.1", "localhost")
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    certificate.cert_chain_pems[0].write_to_path(str(cert))
    certificate.private_key_pem.write_to_path(str(key))
    context = ssl.create_default_context()
    authority.configure_trust(context)
    serve = start_serve(
        tmp_path / "data", committed_tables, "--no-ui", "--tls-cert", str(cert),
        "--tls-key", str(key), verify=context,
    )  # fmt: skip
    try:
        assert serve.api.startswith("https://")
        assert f"sign in (once) at {serve.api}/login?ticket=" in serve.log.read_text()
        signed_in = httpx.get(serve.login_url, verify=context, follow_redirects=False)
        assert signed_in.status_code == 303
        assert "; Secure" in signed_in.headers["set-cookie"]
        with pytest.raises(httpx.HTTPError):  # no plain HTTP on the TLS port
            httpx.get(serve.api.replace("https://", "http://") + "/api/v1/health")
    finally:
        serve.process.terminate()
        serve.process.wait(30)
        serve.http.close()


def test_the_client_drives_the_station_and_raises_its_problems(serve: Serve) -> None:
    from app.api.schemas.responses import StateOut, TrainingJobOut
    from app.client import StationClient, StationProblemError

    token = serve.token("client-operator", "engineer")
    with StationClient(serve.api, token=token) as station:
        assert station.me().role == "engineer"
        assert station.health().status == "ready"
        station.reset() if station.state().estop else None
        # The world, edited while the arm is at rest, and the edit undone.
        crate = {"kind": "box", "center_ft": [-20.0, 5.0, 3.0], "size_ft": [2.0, 3.0, 4.0]}
        added = station.put_object("crate", crate)
        assert added.created and added.world.revision == 1 and not added.table.fits
        assert station.world().objects[0].name == "crate"
        assert station.world_object("crate").kind == "box"
        with pytest.raises(StationProblemError) as parked:
            station.plan_sweep((18.0, 24.0, -3.0, 3.0))
        assert parked.value.slug == "table-not-for-world"
        assert station.delete_object("crate").table.fits
        assert station.plan_sweep((18.0, 24.0, -3.0, 3.0), standoff_ft=3.0).lines > 0
        state = station.set_mode("teleop")
        assert isinstance(state, StateOut) and state.mode == "teleop"
        with pytest.raises(StationProblemError) as refused:
            station.set_joints({"stage1_pitch": 99.0})
        assert refused.value.status == 422 and "outside its limits" in refused.value.detail
        with pytest.raises(StationProblemError) as wrong:
            station.set_joints({"stage1_pitch": "30"})  # type: ignore[dict-item]
        assert wrong.value.slug == "validation-error"
        states = []
        for state in station.stream(rate_hz=10):
            states.append(state)
            if len(states) == 5:
                break
        ticks = [s.tick for s in states]
        assert ticks == sorted(ticks) and len(set(ticks)) == 5
        # At most 10 a second: states at least 5 ticks of 20 ms apart (minus half a tick).
        gaps_s = [b.time_s - a.time_s for a, b in itertools.pairwise(states)]
        assert min(gaps_s) >= 0.1 - 0.01 - 1e-6, gaps_s
        assert station.plan(25.0, 0.0, 15.0).duration_s >= 0
        assert len(station.ik([[25.0, 0.0, 15.0]]).ok) == 1
        assert "default" in [t.name for t in station.tables()]
        assert station.audit(user="client-operator", kind="joints")[0].outcome == "refused"
        with pytest.raises(StationProblemError) as missing:
            station.job("no-such-job")
        assert missing.value.status == 404
        # A job, followed through its events to the end: a grid of a few nodes.
        job = station.start_training(
            "client-few", grid={"kind": "plane", "spacing_ft": 8.0}, settings={"solve_passes": 20}
        )
        finished = station.wait_for_job(job.id)
        assert isinstance(finished, TrainingJobOut) and finished.status == "succeeded"
        assert finished.id in [j.id for j in station.jobs(status="succeeded")]
        assert station.table("client-few").name == "client-few"
        assert station.table_plot("client-few").startswith(b"\x89PNG")
    with StationClient(serve.api) as nobody, pytest.raises(StationProblemError) as anonymous:
        nobody.state()
    assert anonymous.value.status == 401 and anonymous.value.slug == "sign-in-required"


def test_the_client_holds_a_jog_and_lets_go(serve: Serve) -> None:
    from app.client import StationClient, StationProblemError

    token = serve.token("client-jogger", "operator")
    with StationClient(serve.api, token=token) as station:
        station.reset() if station.state().estop else None
        station.set_mode("robotic")
        start = station.state().tcp_commanded_ft
        assert start is not None
        with station.jog((0.0, 0.0, 0.3)) as held:
            time.sleep(1.0)
            held.set((0.0, 0.0, 0.0))  # let go inside the block: the jog ends by itself
        serve.wait(lambda: station.state().at_rest, "the arm at rest after the jog")
        state = station.state()
        assert state.servo is not None and state.servo.ended is not None
        assert state.tcp_commanded_ft is not None
        assert state.tcp_commanded_ft.z_ft > start.z_ft + 0.05
        assert state.tcp_commanded_ft.x_ft == pytest.approx(start.x_ft, abs=0.01)
        with pytest.raises(StationProblemError) as bad:
            station.servo((0.0, 0.0, 0.3), frame="world")
        assert bad.value.status == 422
        station.set_mode("stopped")
        with pytest.raises(StationProblemError) as mode, station.jog((0.1, 0.0, 0.0)):
            pass
        assert mode.value.status == 409 and "robotic" in mode.value.detail


def test_the_client_lists_and_downloads_the_recording_being_written(
    serve: Serve, tmp_path: Path
) -> None:
    from app.client import StationClient, StationProblemError
    from app.recorder.read import about

    token = serve.token("client-recordings", "engineer")
    with StationClient(serve.api, token=token) as station:
        # The recorder's first chunk (1 MB of messages) is on disk after a few seconds.
        serve.wait(lambda: station.recordings().files[-1].states > 0, "a recorded chunk", 60.0)
        listing = station.recordings()
        newest = listing.files[-1]
        assert not newest.complete and listing.total_bytes >= newest.bytes > 0
        assert listing.cap_bytes == 10 * 10**9
        out = station.download_recording(newest.name, tmp_path / newest.name)
        data = out.read_bytes()
        written = (serve.data / "recordings" / newest.name).read_bytes()
        assert newest.bytes <= len(data) <= len(written) and written[: len(data)] == data
        assert about(out).states >= newest.states
        with pytest.raises(FileExistsError):
            station.download_recording(newest.name, out)
        with pytest.raises(StationProblemError) as outside:
            station.download_recording("../station.sqlite3", tmp_path / "store")
        assert outside.value.status == 422 and outside.value.slug == "invalid-recording-name"
        assert not (tmp_path / "store").exists()
    with StationClient(serve.api, token=serve.token("client-viewer", "viewer")) as viewer:
        with pytest.raises(StationProblemError) as refused:
            viewer.recordings()
        assert refused.value.status == 403
