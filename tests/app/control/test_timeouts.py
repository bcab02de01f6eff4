"""An answer means what it says: a command the controller answers late is cancelled there
before the answer says "refused", and a refused command moves nothing. When even the
cancel goes unanswered the arm is e-stopped, so the command cannot take effect unseen."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest
from _station_helpers import assert_problem, signed_in_client

from app.errors import ControllerUnavailableError
from app.settings import Settings
from app.station import Station
from emma.control.controller import CancelledCommandError


@pytest.fixture
def slow_planner(make_settings: Callable[..., Settings]) -> Iterator[Callable[[float], Station]]:
    stations: list[Station] = []

    def start(plan_delay_s: float) -> Station:
        settings = make_settings(
            plan_delay_s=plan_delay_s, command_timeout_s=1.0, eager_workers=False
        )
        station = Station(settings)
        station.start()
        assert station.wait_ready(300.0)
        stations.append(station)
        station.controller.set_mode("robotic")
        return station

    yield start
    for station in stations:
        station.close()


def _target(station: Station) -> list[float]:
    tcp = station.controller.state.tcp_ft
    return [float(tcp[0]) + 1.0, float(tcp[1]), float(tcp[2])]


def test_a_timed_out_command_is_cancelled_and_moves_nothing(
    slow_planner: Callable[[float], Station],
) -> None:
    station = slow_planner(2.0)  # answered after 2 s; given up after 1 s
    started = time.monotonic()
    with pytest.raises(CancelledCommandError, match="cancelled"):
        station.set_target_ft(_target(station))
    assert time.monotonic() - started < 3.0 + 1.0
    time.sleep(1.0)  # the plan has long been ready: had it been installed, the arm would move
    state = station.controller.state
    assert state.target_ft is None and state.path_ft is None and state.at_rest
    assert state.rejected is not None and "cancelled" in state.rejected
    assert not state.estopped  # the controller answered the cancel: no stop was needed


def test_the_api_answer_and_the_audit_agree_on_a_timed_out_command(
    slow_planner: Callable[[float], Station],
) -> None:
    station = slow_planner(2.0)
    with signed_in_client(station, "operator", name="ana") as ana:
        x, y, z = _target(station)
        response = ana.put("/api/v1/target", json={"x_ft": x, "y_ft": y, "z_ft": z})
        assert_problem(response, 503, "cancelled")
    station.audit.flush()
    [record] = station.audit.query(kind="target", limit=1)
    assert record.outcome == "refused" and "cancelled" in str(record.reason)
    assert station.controller.state.target_ft is None


def test_an_unanswered_cancel_stops_the_arm(slow_planner: Callable[[float], Station]) -> None:
    station = slow_planner(5.0)  # beyond the timeout and the cancel's grace
    with pytest.raises(ControllerUnavailableError, match="e-stopped"):
        station.set_target_ft(_target(station))
    state = station.state_after(-1, timeout_s=2.0, until=lambda s: bool(s.estopped))
    assert state.estopped and "not answered" in " ".join(state.stop_reasons)
    time.sleep(3.0)  # the plan comes back meanwhile: it is dropped
    state = station.controller.state
    assert state.target_ft is None and state.path_ft is None and state.estopped
