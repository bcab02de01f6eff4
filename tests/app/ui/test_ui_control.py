"""One operator at a time with requests, on a real controller (fake clock, no browser)."""

import pytest

from app.ui._control import ControlRequests
from emma import Controller, FakeClock, default_model
from emma.control.controller import ControlHeldError


@pytest.fixture
def controller() -> Controller:
    return Controller(default_model(), None, clock=FakeClock())


def test_the_first_browser_takes_free_control(controller):
    requests = ControlRequests(controller)
    assert requests.take("browser-1") is None
    assert controller.operator == "browser-1"
    assert requests.asking() == ()


def test_a_watcher_asks_and_still_cannot_command(controller):
    requests = ControlRequests(controller)
    requests.take("browser-1")
    assert requests.take("browser-2") is None
    assert controller.operator == "browser-1"
    assert requests.asking() == ("browser-2",)
    with pytest.raises(ControlHeldError):
        controller.set_mode("teleop", client_id="browser-2")
    # Asking twice is one request; requests are kept oldest first.
    requests.take("browser-2")
    requests.take("browser-3")
    assert requests.asking() == ("browser-2", "browser-3")


def test_release_hands_control_to_the_oldest_requester(controller):
    requests = ControlRequests(controller)
    requests.take("browser-1")
    requests.take("browser-2")
    requests.take("browser-3")
    assert requests.release("browser-1").to == "browser-2"
    assert controller.operator == "browser-2"
    controller.set_mode("teleop", client_id="browser-2")
    # Browser 3 asked browser 1, who no longer holds control: its request lapsed.
    assert requests.asking() == ()
    with pytest.raises(ControlHeldError):
        controller.set_mode("stopped", client_id="browser-1")


def test_release_with_nobody_asking_frees_control(controller):
    requests = ControlRequests(controller)
    requests.take("browser-1")
    assert requests.release("browser-1").to is None
    assert controller.operator is None
    # Only the holder can release.
    requests.take("browser-2")
    assert requests.release("browser-1").to is None
    assert controller.operator == "browser-2"


def test_the_holder_declines_and_keeps_control(controller):
    requests = ControlRequests(controller)
    requests.take("browser-1")
    requests.take("browser-2")
    assert requests.decline("browser-2") is not None  # not the holder's to decline
    assert requests.decline("browser-1") is None
    assert requests.asking() == ()
    assert controller.operator == "browser-1"


def test_a_requester_withdraws_or_disconnects(controller):
    requests = ControlRequests(controller)
    requests.take("browser-1")
    requests.take("browser-2")
    requests.take("browser-3")
    requests.withdraw("browser-2")
    requests.forget("browser-3")
    assert requests.asking() == ()
    assert requests.release("browser-1").to is None


def test_control_frees_itself_when_the_holder_disconnects(controller):
    requests = ControlRequests(controller)
    requests.take("browser-1")
    controller.set_mode("teleop", client_id="browser-1")
    controller.run_ticks(2)
    requests.take("browser-2")
    controller.operator_disconnected("browser-1")
    requests.forget("browser-1")
    state = controller.run_ticks(1)
    assert controller.operator is None
    assert state.mode == "stopped"
    assert any("browser-1 disconnected" in reason for reason in state.stop_reasons)
    # The request was browser 1's to answer: it lapsed; control is free for anyone.
    assert requests.asking() == ()
    assert requests.take("browser-3") is None
    assert controller.operator == "browser-3"


def test_control_frees_itself_when_the_holder_goes_silent(controller):
    requests = ControlRequests(controller)
    requests.take("browser-1")
    controller.set_mode("teleop", client_id="browser-1")
    requests.take("browser-2")
    controller.run_for(0.9)
    assert controller.operator == "browser-1"
    state = controller.run_for(0.2)  # no heartbeat for 1.1 s: the watchdog
    assert controller.operator is None
    assert state.mode == "stopped"
    assert any("browser-1 silent" in reason for reason in state.stop_reasons)
    assert requests.asking() == ()
