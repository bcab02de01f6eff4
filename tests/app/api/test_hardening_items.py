"""The smaller findings of the hardening issue, one test each (the record's and the door's
are in tests/app/access/test_record.py and tests/app/door/test_door.py)."""

from __future__ import annotations

import asyncio
import contextlib
import random
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from _station_helpers import assert_problem, signed_in_client
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.cli import main
from app.settings import Settings
from app.station import Station
from app.ui._viser_fixes import LoopSafeEvent
from emma.arm.model import default_model
from emma.control.clock import FakeClock
from emma.control.controller import CommandError, Controller, ModeError
from emma.errors import ModelMismatchError, TableError
from emma.tables.table import load_table

DEFAULT_TABLE = Path(__file__).resolve().parents[3] / "tables" / "default.npz"


def _mutations(count: int, seed: int = 0) -> list[bytes]:
    """Damaged copies of the default table: flipped bytes, cut short, overwritten, padded."""
    source = DEFAULT_TABLE.read_bytes()
    rng = random.Random(seed)
    out = []
    for i in range(count):
        data = bytearray(source)
        kind = i % 4
        if kind == 0:
            for _ in range(rng.randrange(1, 40)):
                data[rng.randrange(len(data))] ^= rng.randrange(1, 256)
        elif kind == 1:
            data = data[: rng.randrange(len(data))]
        elif kind == 2:
            at = rng.randrange(len(data))
            data[at : at + rng.randrange(1, 500)] = rng.randbytes(rng.randrange(1, 500))
        else:
            data += rng.randbytes(rng.randrange(1, 200))
        out.append(bytes(data))
    return out


def test_a_damaged_table_file_is_a_table_error_never_another(tmp_path: Path) -> None:
    model = default_model()
    for i, data in enumerate(_mutations(120)):
        path = tmp_path / f"t{i}.npz"
        path.write_bytes(data)
        # What a damaged file must give (the rare intact copy loads); never another error.
        with contextlib.suppress(TableError, ModelMismatchError):
            load_table(path, model)


def test_damaged_tables_are_listed_with_their_error_and_refused_with_words(
    make_settings: Callable[..., Settings],
    committed_tables: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    settings = make_settings()
    (settings.data / "tables").mkdir(parents=True, exist_ok=True)
    for i, data in enumerate(_mutations(8, seed=1)):
        (settings.data / "tables" / f"broken{i}.npz").write_bytes(data)
    with (
        Station(settings, clock=FakeClock()) as station,
        signed_in_client(station, "engineer") as client,
    ):
        listed = client.get("/api/v1/tables")
        assert listed.status_code == 200
        broken = [t for t in listed.json() if t["name"].startswith("broken")]
        assert len(broken) == 8
        # Each is listed with its error, or (a copy padded at its end) loads whole.
        assert all(bool(t["error"]) != bool(t["stats"]) for t in broken)
        for table in (t for t in broken if t["error"]):
            for url in (table["url"], table["plot_url"]):
                assert client.get(url).status_code in (404, 422), url
            answer = client.put("/api/v1/controller/table", json={"name": table["name"]})
            assert answer.status_code in (409, 422)
    code = main(["serve", "--no-ui", "--data", str(settings.data), "--table", "broken0"])
    assert code == 2 and "Traceback" not in capsys.readouterr().err


def test_a_state_stream_opened_while_the_controller_starts_waits_for_its_state(
    make_settings: Callable[..., Settings],
) -> None:
    station = Station(make_settings())
    try:
        station.start()  # compiling: no state yet
        with (
            signed_in_client(station, "viewer") as client,
            client.stream("GET", "/api/v1/state/stream", params={"rate_hz": 50}) as events,
        ):
            kinds = []
            for line in events.iter_lines():
                if line.startswith("event:"):
                    kinds.append(line.split(":", 1)[1].strip())
                elif line.startswith("data:") and kinds and kinds[-1] == "state":
                    assert '"tick"' in line
                    break
            # It said the controller was not there yet, or came straight to the states.
            assert set(kinds) <= {"unavailable", "state"} and kinds[-1] == "state"
    finally:
        station.close()


def test_a_viser_message_event_may_be_set_from_any_thread() -> None:
    """viser sets its buffer's event from the UI's threads: a plain asyncio.Event then fails
    now and then with "deque mutated during iteration"; ours never does and still wakes."""

    async def run() -> int:
        event = LoopSafeEvent()
        loop = asyncio.get_running_loop()
        stop = threading.Event()
        errors: list[BaseException] = []

        def setter() -> None:
            while not stop.is_set():
                try:
                    event.set()
                    loop.call_soon_threadsafe(event.set)
                except RuntimeError as error:  # the loop closed at the end
                    errors.append(error)

        threads = [threading.Thread(target=setter) for _ in range(4)]
        for thread in threads:
            thread.start()
        woken = 0
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            waiters = [asyncio.ensure_future(event.wait()) for _ in range(8)]
            await asyncio.wait_for(asyncio.gather(*waiters), timeout=5.0)
            woken += len(waiters)
            event.clear()
        stop.set()
        for thread in threads:
            thread.join()
        assert not [e for e in errors if "mutated" in str(e)]
        return woken

    assert asyncio.run(run()) > 0


def test_reset_waits_for_the_arm_to_rest_as_the_state_says() -> None:
    controller = Controller(default_model(), None, clock=FakeClock())
    controller.set_mode("teleop")
    q = np.asarray(controller.state.joint_targets).copy()
    q[0] += 1.0
    controller.set_joint_targets(q)
    controller.run_ticks(100)  # moving at the mast's speed limit
    controller.estop("test")
    refusals = 0
    for _ in range(400):
        state = controller.step()
        try:
            controller.reset()
        except ModeError:
            refusals += 1
            assert not controller.state.at_rest  # refused only while the state says so
            continue
        assert state.at_rest, "reset accepted while the state said at_rest: false"
        break
    else:
        pytest.fail("the arm never came to rest")
    assert refusals > 0


def test_a_speed_scale_too_small_to_see_is_refused(station: Station) -> None:
    controller = Controller(default_model(), None, clock=FakeClock())
    for scale in (5e-324, 1e-9, 0.0099):
        with pytest.raises(CommandError, match=r"from 0\.01 to 1"):
            controller.set_speed_scale(scale)
    controller.set_speed_scale(0.01)
    with signed_in_client(station, "operator") as client:
        assert_problem(client.put("/api/v1/speed", json={"speed_scale": 5e-324}), 422)


def test_a_host_with_more_than_a_port_and_two_hosts_are_refused(station: Station) -> None:
    client = TestClient(create_app(station))
    for host in ("localhost:18080@evil.example", "localhost:80:80", "localhost/x"):
        assert_problem(client.get("/api/v1/health", headers={"host": host}), 403)
    two = client.get("/api/v1/health", headers=[("host", "testserver"), ("host", "evil.example")])
    assert_problem(two, 403, "one Host header")
    assert client.get("/api/v1/health").status_code == 200


def test_signing_out_needs_a_post(station: Station) -> None:
    station.access.add_user("ana", "operator", "correct horse battery")
    with TestClient(create_app(station), headers={"origin": "http://testserver"}) as browser:
        browser.post("/login", data={"user": "ana", "password": "correct horse battery"})
        page = browser.get("/logout")  # a link, an image on another page: nothing happens
        assert page.status_code == 200 and 'method="post"' in page.text
        assert browser.get("/api/v1/me").json()["user"] == "ana"
        browser.post("/logout", follow_redirects=False)
        assert browser.get("/api/v1/me").json()["user"] is None
