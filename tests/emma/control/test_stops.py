"""The stops on their own: e-stop requests latched by the tick, the fault, the note."""

from __future__ import annotations

import threading

import pytest

from emma.control.stops import Stops
from emma.errors import ModeError


def test_requests_wait_for_the_tick_and_the_first_reason_is_kept() -> None:
    stops = Stops(None, now=0.0)
    stops.require_unlatched("jog")  # nothing holds the arm
    stops.request("e-stop (first)", 1.5)
    stops.request("e-stop (second)", 1.6)
    assert stops.pending and stops.estop is None
    with pytest.raises(ModeError, match="jog is refused: the e-stop is latched"):
        stops.require_unlatched("jog")  # asked for is enough to refuse motion
    assert stops.latch() == 2
    assert not stops.pending and stops.latch() == 0
    assert (stops.estop, stops.estop_received) == ("e-stop (first)", 1.5)
    stops.request("e-stop (third)", 2.0)
    stops.latch()
    assert stops.estop == "e-stop (first)"  # latched: later ones change nothing


def test_a_fault_latches_and_reset_clears_everything_but_pending_requests() -> None:
    stops = Stops(None, now=0.0)
    stops.latch_fault("following error")
    stops.latch_fault("internal error")
    assert stops.fault == "following error"
    with pytest.raises(ModeError, match="refused: fault: following error"):
        stops.require_unlatched("a sweep")
    stops.note = "operator lost"
    assert stops.reasons() == ["fault: following error", "operator lost"]
    stops.request("e-stop (op)", 3.0)
    stops.clear()
    assert (stops.estop, stops.fault, stops.note, stops.estop_received) == (None,) * 4
    assert stops.pending  # a request made meanwhile is latched by the next tick


def test_starting_latched_says_why_and_since_when() -> None:
    stops = Stops("controller restarted after a loss", now=42.0)
    assert stops.estop_received == 42.0
    assert stops.latched() == ["controller restarted after a loss"]
    stops.latch_fault("x")
    assert stops.latched() == ["controller restarted after a loss", "x"]
    assert stops.reasons() == ["controller restarted after a loss", "fault: x"]


def test_requests_from_many_threads_are_all_latched() -> None:
    stops = Stops(None, now=0.0)
    threads = [
        threading.Thread(target=lambda k=k: [stops.request(f"e{k}", 0.0) for _ in range(500)])
        for k in range(4)
    ]
    for thread in threads:
        thread.start()
    latched = 0
    while any(thread.is_alive() for thread in threads):
        latched += stops.latch()
    for thread in threads:
        thread.join()
    assert latched + stops.latch() == 2000
