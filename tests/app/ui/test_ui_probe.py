"""The operator watchdog's probe of a page: answers are heartbeats, silence stops the arm."""

import threading
import time

import pytest

from app.ui._probe import PROBE_KEY, LivenessProbe, viser_round_trip
from emma import Controller, ControllerSettings, default_model


class FakePage:
    """A page that answers round trips at once while `alive`, else never (a frozen tab)."""

    def __init__(self) -> None:
        self.alive = threading.Event()
        self.alive.set()
        self.in_flight = 0
        self.most_in_flight = 0
        self._lock = threading.Lock()

    def round_trip(self, *, timeout_s: float) -> None:
        with self._lock:
            self.in_flight += 1
            self.most_in_flight = max(self.most_in_flight, self.in_flight)
        try:
            if not self.alive.wait(timeout_s) or not self.alive.is_set():
                raise TimeoutError("no answer")
        finally:
            with self._lock:
                self.in_flight -= 1


def _wait(predicate, timeout_s: float, what: str) -> float:
    start = time.monotonic()
    while not predicate():
        assert time.monotonic() - start < timeout_s, f"{what} within {timeout_s} s"
        time.sleep(0.01)
    return time.monotonic() - start


def test_each_answer_of_the_page_is_reported():
    page = FakePage()
    answers: list[float] = []
    probe = LivenessProbe(page.round_trip, on_answer=answers.append, period_s=0.05, timeout_s=0.5)
    try:
        _wait(lambda: len(answers) >= 5, 5.0, "five answers")
    finally:
        probe.stop()
    assert all(rtt >= 0.0 for rtt in answers)


def test_a_silent_page_gets_no_more_than_max_in_flight_requests():
    page = FakePage()
    page.alive.clear()
    answers: list[float] = []
    probe = LivenessProbe(
        page.round_trip, on_answer=answers.append, period_s=0.02, timeout_s=0.3, max_in_flight=3
    )
    try:
        _wait(lambda: page.most_in_flight >= 3, 5.0, "three requests out")
        time.sleep(0.2)
    finally:
        probe.stop()
    assert page.most_in_flight == 3
    assert answers == []


def test_the_probe_period_must_be_shorter_than_its_timeout():
    with pytest.raises(ValueError, match="period_s"):
        LivenessProbe(FakePage().round_trip, on_answer=print, period_s=1.0, timeout_s=1.0)


def test_a_viser_client_is_probed_through_its_local_storage():
    asked: list[tuple[str, float | None]] = []

    class Storage:
        def get_item(self, key: str, timeout: float | None = None) -> str | None:
            asked.append((key, timeout))
            return None

    class Client:
        local_storage = Storage()

    round_trip = viser_round_trip(Client())
    assert round_trip is not None
    round_trip(timeout_s=0.7)
    assert asked == [(PROBE_KEY, 0.7)]
    assert viser_round_trip(object()) is None


def test_a_frozen_page_brings_a_controlled_stop():
    # Real threads on the real clock (the probe's pacing and the watchdog meet here), so the
    # watchdog gets 3 s rather than 1: a starved thread on a loaded machine must not look
    # like a frozen page. The 1-s watchdog itself is tested on a fake clock
    # (tests/emma/control/test_controller.py, tests/app/ui/test_ui_control.py).
    settings = ControllerSettings(operator_timeout_s=3.0)
    controller = Controller(default_model(), None, settings=settings)  # its own thread
    controller.start()
    page = FakePage()
    probe = LivenessProbe(
        page.round_trip,
        on_answer=lambda rtt_s: controller.operator_heartbeat("browser-1"),
        period_s=0.25,
        timeout_s=3.0,
    )
    try:
        assert controller.claim_operator("browser-1")
        controller.set_mode("teleop", client_id="browser-1")
        time.sleep(1.5)  # the answers keep control
        assert controller.operator == "browser-1"
        page.alive.clear()  # the tab freezes
        # The published state (the tick that released control publishes it at its end).
        _wait(lambda: controller.state.operator is None, 30.0, "the watchdog")
        state = controller.state
    finally:
        probe.stop()
        controller.stop()
    assert state.mode == "stopped"
    assert any("browser-1 silent" in reason for reason in state.stop_reasons)
