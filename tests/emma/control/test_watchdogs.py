"""The watchdogs on their own: the operator rule, the holder's silence, the link."""

from __future__ import annotations

import pytest

from emma.control.clock import FakeClock
from emma.control.watchdogs import Watchdogs
from emma.errors import ControlHeldError


def watchdogs(link_timeout_s: float | None = 0.5) -> tuple[Watchdogs, FakeClock]:
    clock = FakeClock(10.0)
    return Watchdogs(clock, operator_timeout_s=1.0, link_timeout_s=link_timeout_s), clock


def test_one_holder_at_a_time_and_others_are_refused() -> None:
    w, _ = watchdogs()
    w.require(None)  # nobody holds control: the REST API may command
    assert w.claim("a") and not w.claim("b") and w.claim("a")
    w.require("a")
    with pytest.raises(ControlHeldError, match=r"operator a holds control.*the REST API"):
        w.require(None)
    with pytest.raises(ControlHeldError, match="from b are refused"):
        w.require("b")
    w.release("b")  # not the holder: ignored
    assert w.operator == "a"
    w.release("a")
    assert w.operator is None and w.claim("b")


def test_a_silent_holder_is_lost_and_heartbeats_and_commands_keep_it() -> None:
    w, clock = watchdogs()
    w.claim("a")
    clock.advance(0.9)
    w.heartbeat("a")
    clock.advance(0.9)
    w.require("a")  # a command from the holder counts as a heartbeat
    clock.advance(0.9)
    w.heartbeat("b")  # from another: ignored
    assert w.operator_silent(clock.now()) is None
    clock.advance(0.2)
    assert w.operator_silent(clock.now()) == "operator lost: a silent for 1.10 s"
    assert w.operator is None and w.operator_silent(clock.now()) is None


def test_a_disconnect_releases_control_only_from_the_holder() -> None:
    w, _ = watchdogs()
    w.claim("a")
    assert not w.disconnected("b") and w.operator == "a"
    assert w.disconnected("a") and w.operator is None


def test_the_link_times_out_only_while_the_arm_may_move() -> None:
    w, clock = watchdogs()
    w.claim("a")
    clock.advance(0.6)
    assert w.link_silent(clock.now(), moving=False) is None and w.operator == "a"
    assert w.link_silent(clock.now(), moving=True) == (
        "link lost: the station was silent for 0.60 s"
    )
    assert w.operator is None
    w.link_heartbeat()
    assert w.link_silent(clock.now(), moving=True) is None


def test_a_reported_link_loss_is_given_once_even_at_rest() -> None:
    w, clock = watchdogs(link_timeout_s=None)
    w.claim("a")
    clock.advance(100.0)
    assert w.link_silent(clock.now(), moving=True) is None  # no time-out set
    w.link_lost("web tier gone")
    assert w.link_silent(clock.now(), moving=False) == "web tier gone"
    assert w.operator is None and w.link_silent(clock.now(), moving=True) is None
