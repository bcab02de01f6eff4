"""The replay's playhead: time moves at speed x the wall clock's while playing, stops at
the end, holds within the recording; a speed outside 0.1x to 10x is refused."""

from __future__ import annotations

import pytest

from app.replay.playhead import SPEEDS, Playhead

S = 10**9


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_playing_moves_at_speed_times_the_wall_clock() -> None:
    clock = Clock()
    head = Playhead(5 * S, 65 * S, clock=clock)
    assert head.time_ns == 5 * S and not head.playing
    clock.now += 3.0
    assert head.advance() == 5 * S  # paused: time stands
    head.play()
    clock.now += 2.0
    assert head.advance() == 7 * S
    head.set_speed(10.0)
    clock.now += 0.5
    assert head.advance() == 12 * S
    head.set_speed(0.1)
    clock.now += 10.0
    assert head.advance() == 13 * S
    head.pause()
    clock.now += 10.0
    assert head.advance() == 13 * S


def test_a_change_of_speed_keeps_what_played_at_the_old_one() -> None:
    clock = Clock()
    head = Playhead(0, 100 * S, clock=clock)
    head.play()
    clock.now += 1.0
    head.set_speed(5.0)  # not advanced since: the second at 1x counts first
    clock.now += 1.0
    assert head.advance() == 6 * S


def test_playing_stops_at_the_end_and_plays_again_from_the_start() -> None:
    clock = Clock()
    head = Playhead(0, 10 * S, clock=clock)
    head.play()
    clock.now += 60.0
    assert head.advance() == 10 * S and not head.playing
    head.play()
    assert head.time_ns == 0 and head.playing


def test_a_seek_holds_within_the_recording() -> None:
    head = Playhead(10 * S, 20 * S, clock=Clock())
    assert head.seek(15 * S + 1) == 15 * S + 1
    assert head.seek(0) == 10 * S and head.seek(99 * S) == 20 * S


@pytest.mark.parametrize("speed", [0.0, 0.05, 10.5, -1.0])
def test_a_speed_outside_the_timelines_range_is_refused(speed: float) -> None:
    head = Playhead(0, S, clock=Clock())
    with pytest.raises(ValueError, match=r"0\.1x to 10x"):
        head.set_speed(speed)
    assert head.speed == 1.0


def test_times_since_the_epoch_keep_every_ns() -> None:
    clock = Clock()
    start = 1_798_162_149_695_257_001  # past a float's exact integers
    head = Playhead(start, start + 3600 * S, clock=clock)
    assert head.seek(start + 7) == start + 7 == head.time_ns
    head.play()
    clock.now += 0.25
    assert head.advance() == start + 7 + S // 4


def test_the_timeline_offers_point_one_to_ten_times() -> None:
    assert SPEEDS[0] == 0.1 and SPEEDS[-1] == 10.0 and 1.0 in SPEEDS
    assert list(SPEEDS) == sorted(SPEEDS)
