"""The hang watch: a controller silent while the watcher watches is hung; a watcher that
woke late (its process busy) judges nothing from the time it did not watch."""

from __future__ import annotations

from app.control.client import HANG_TIMEOUT_S, HEARTBEAT_PERIOD_S, HangWatch


def watch_for(watch: HangWatch, start: float, seconds: float, sequence: int = 0) -> float:
    """Look every heartbeat period for `seconds` with the board at `sequence`; the last
    silence seen."""
    now, silent = start, 0.0
    while now < start + seconds:
        now += HEARTBEAT_PERIOD_S
        silent = watch.silent_s(sequence, now, started_at=0.0)
    return silent


def test_a_silence_watched_throughout_is_a_hang() -> None:
    watch = HangWatch(0, 0.0)
    assert watch_for(watch, 0.0, 0.5) < HANG_TIMEOUT_S
    assert watch_for(watch, 0.5, 0.7) > HANG_TIMEOUT_S


def test_new_states_keep_it_alive() -> None:
    watch = HangWatch(0, 0.0)
    for tick in range(1, 40):
        assert watch.silent_s(tick, tick * HEARTBEAT_PERIOD_S, 0.0) == 0.0


def test_a_watcher_that_woke_late_does_not_call_a_hang() -> None:
    watch = HangWatch(0, 0.0)
    watch_for(watch, 0.0, 0.3)
    # Asleep for 2 s (the web tier held the interpreter): the board did not change, but
    # nobody watched it, so this is no silence.
    assert watch.silent_s(0, 2.3, 0.0) == 0.0
    # Silence watched from then on is judged as usual.
    assert watch_for(watch, 2.3, 0.5) < HANG_TIMEOUT_S
    assert watch_for(watch, 2.8, 0.7) > HANG_TIMEOUT_S


def test_no_silence_counts_before_the_process_started() -> None:
    watch = HangWatch(0, 0.0)
    assert watch.silent_s(0, 0.1, started_at=5.0) < 0.0
