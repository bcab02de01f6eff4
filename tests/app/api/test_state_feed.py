"""The state feed: one serialisation per tick shared by every reader; stream readers woken by
the controller's next state, not by a poll."""

from __future__ import annotations

import asyncio
import json

from app.api.feed import StateFeed
from app.station import Station


def test_readers_share_one_serialisation_per_tick(station: Station) -> None:
    feed = StateFeed(station)
    first = feed.latest()
    assert feed.latest() is first and feed.builds == 1
    station.controller.run_for(0.1)
    later = feed.latest()
    assert later.tick > first.tick and feed.builds == 2
    assert json.loads(later.json)["tick"] == later.tick
    assert json.loads(later.json)["time_s"] == later.time_s


def test_a_stream_reader_wakes_at_the_next_state_and_not_before(station: Station) -> None:
    feed = StateFeed(station)
    start = feed.latest()

    async def scenario() -> None:
        waiting = asyncio.create_task(feed.next_after(start.tick, timeout_s=10.0))
        await asyncio.sleep(0.1)
        assert not waiting.done()  # the fake clock has not moved: no new state
        await asyncio.to_thread(station.controller.run_for, 0.02)  # one tick
        item = await asyncio.wait_for(waiting, 5.0)
        assert item is not None and item.tick > start.tick
        # No newer state within the time-out: None, so the stream can look at shutdown.
        assert await feed.next_after(item.tick, timeout_s=0.05) is None
        # A reader behind the newest state gets it at once.
        assert await feed.next_after(start.tick, timeout_s=0.0) == item

    try:
        asyncio.run(scenario())
        asyncio.run(_next_state(feed, station))  # served from another event loop now
    finally:
        feed.close()


async def _next_state(feed: StateFeed, station: Station) -> None:
    start = feed.latest()
    waiting = asyncio.create_task(feed.next_after(start.tick, timeout_s=10.0))
    await asyncio.to_thread(station.controller.run_for, 0.02)
    item = await asyncio.wait_for(waiting, 5.0)
    assert item is not None and item.tick > start.tick
