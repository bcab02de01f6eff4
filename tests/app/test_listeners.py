"""Listeners: subscribe, notify in order, unsubscribe, and a failing listener isolated."""

from __future__ import annotations

import pytest

from app.listeners import Listeners


def test_listeners_are_told_in_order_until_they_unsubscribe() -> None:
    seen: list[tuple[str, int]] = []
    listeners: Listeners[int] = Listeners("test")
    stop_a = listeners.subscribe(lambda v: seen.append(("a", v)))
    listeners.subscribe(lambda v: seen.append(("b", v)))
    listeners.notify(1)
    stop_a()
    stop_a()  # idempotent
    listeners.notify(2)
    assert seen == [("a", 1), ("b", 1), ("b", 2)]


def test_a_failing_listener_is_reported_and_the_others_still_told(
    capsys: pytest.CaptureFixture[str],
) -> None:
    seen: list[int] = []
    listeners: Listeners[int] = Listeners("job")

    def broken(value: int) -> None:
        raise RuntimeError("listener bug")

    listeners.subscribe(broken)
    listeners.subscribe(seen.append)
    listeners.notify(7)
    assert seen == [7]
    assert "a job listener failed: RuntimeError('listener bug')" in capsys.readouterr().err
