"""The state board: the newest state for anybody, every state in turn for a reader that
keeps up, and never a torn or overwritten one."""

from __future__ import annotations

import pytest

from app.control.board import BoardFullError, StateBoard


def test_the_newest_state_and_nothing_before_the_first() -> None:
    board = StateBoard.create()
    assert board.latest() == (0, None) and board.read(1) is None
    assert board.publish(b"one") == 1 and board.publish(b"two") == 2
    assert board.latest() == (2, b"two")
    assert board.read(1) == b"one"  # two slots: the one before is still there
    board.publish(b"three")
    assert board.read(1) is None and board.read(3) == b"three"


def test_a_reader_of_a_ring_reads_every_state_in_turn_until_it_is_lapped() -> None:
    ring = StateBoard.create(slots=8, slot_bytes=64)
    for k in range(1, 9):
        ring.publish(f"state {k}".encode())
    assert [ring.read(k) for k in range(1, 9)] == [f"state {k}".encode() for k in range(1, 9)]
    ring.publish(b"state 9")  # the writer laps the reader's oldest slot
    assert ring.read(1) is None and ring.read(2) == b"state 2" and ring.read(9) == b"state 9"
    assert ring.read(10) is None  # not written yet


def test_another_process_sees_the_layout_from_the_memory() -> None:
    ring = StateBoard.create(slots=16, slot_bytes=128)
    ring.publish(b"x")
    other = StateBoard(ring.memory)  # as the door or the recorder opens it
    assert (other.slots, other.slot_bytes) == (16, 128) and other.latest() == (1, b"x")


def test_a_state_too_large_for_a_slot_is_refused_and_the_board_unchanged() -> None:
    ring = StateBoard.create(slots=4, slot_bytes=64)
    ring.publish(b"small")
    with pytest.raises(BoardFullError, match="does not fit a slot of 64 bytes"):
        ring.publish(b"x" * 100)
    assert ring.latest() == (1, b"small")


def test_a_slot_being_written_is_never_returned() -> None:
    ring = StateBoard.create(slots=4, slot_bytes=64)
    ring.publish(b"whole")
    view = memoryview(ring.memory).cast("B")
    at = 64 + 1 * 64  # state 1's slot
    view[at + 24] ^= 0xFF  # a byte changed under a reader: the CRC no longer matches
    assert ring.read(1) is None


@pytest.mark.parametrize(("slots", "slot_bytes"), [(1, 1024), (4, 8)])
def test_a_board_too_small_is_refused(slots: int, slot_bytes: int) -> None:
    with pytest.raises(ValueError, match="2 slots or more"):
        StateBoard.create(slots=slots, slot_bytes=slot_bytes)
