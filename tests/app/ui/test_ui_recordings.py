"""The Recordings folder without a browser: the recordings newest first with their start,
duration, size and "cut short", each with its replay and download links; read when built
and on Refresh, a read that fails said in words."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from types import SimpleNamespace
from typing import Any

import pytest
import viser

from app.recorder.read import FileSummary
from app.ui._recordings import (
    LISTED,
    RecordingsPanel,
    duration_words,
    recordings_html,
    size_words,
)

T0 = datetime(2027, 1, 15, 8, 0, 0, tzinfo=UTC)


def _file(start: datetime, seconds: float, size: int, *, complete: bool = True) -> FileSummary:
    name = f"emma-{start:%Y%m%dT%H%M%S}.000Z.mcap"
    end = start + timedelta(seconds=seconds)
    return FileSummary(name, size, start, end, 100, 50, complete)


OLD = _file(T0, 3725.0, 256_400_000)
NEW = _file(T0 + timedelta(hours=2), 750.0, 45_230_000, complete=False)


def test_the_list_is_newest_first_with_its_facts_and_links() -> None:
    text = recordings_html([OLD, NEW])
    assert text.index(NEW.name) < text.index(OLD.name)
    assert "2027-01-15 10:00:00 UTC · 12 min 30 s · 45.2 MB · <b>cut short</b>" in text
    assert "2027-01-15 08:00:00 UTC · 1 h 02 min · 256.4 MB<br>" in text  # closed cleanly
    assert f'<a href="/replay/{NEW.name}" target="_blank" rel="noopener">Replay</a>' in text
    assert f'<a href="/api/v1/recordings/{NEW.name}" download="{NEW.name}">Download</a>' in text


def test_an_empty_folder_and_a_long_one_say_so() -> None:
    assert "No recording yet" in recordings_html([])
    many = [_file(T0 + timedelta(hours=k), 60.0, 1000) for k in range(LISTED + 3)]
    text = recordings_html(many)
    assert text.count("Replay</a>") == LISTED and "and 3 older ones" in text
    assert many[-1].name in text and many[0].name not in text


def test_durations_and_sizes_read_as_a_person_says_them() -> None:
    empty = FileSummary("emma-x.mcap", 10, None, None, 0, 0, True)
    assert duration_words(empty) == ""
    assert duration_words(_file(T0, 4.24, 1)) == "4.2 s"
    assert duration_words(_file(T0, 59.44, 1)) == "59.4 s"
    assert duration_words(_file(T0, 3599.4, 1)) == "59 min 59 s"
    assert [size_words(n) for n in (820_000, 45_230_000, 1_204_000_000)] == [
        "820 kB",
        "45.2 MB",
        "1.20 GB",
    ]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    yield server
    server.stop()


def _click(handle: Any) -> None:
    client = SimpleNamespace(client_id=1)
    event = viser.GuiEvent(client=client, client_id=1, target=handle)  # type: ignore[arg-type]
    for callback in handle._impl.update_cb:
        callback(event)


def test_the_folder_reads_on_refresh_and_says_why_a_read_failed(
    server: viser.ViserServer,
) -> None:
    found: list[list[FileSummary]] = [[OLD]]

    def read() -> list[FileSummary]:
        if not found:
            raise OSError("the recordings folder is not readable")
        return found.pop()

    client = SimpleNamespace(gui=server.gui)
    panel = RecordingsPanel(client, read, order=6.5)  # type: ignore[arg-type]
    assert "Reading the recordings" in panel.text.content
    panel.refresh()
    assert OLD.name in panel.text.content and not panel.refresh_button.disabled
    found.append([OLD, NEW])
    _click(panel.refresh_button)
    assert NEW.name in panel.text.content
    _click(panel.refresh_button)
    assert panel.text.content.endswith(
        "The recordings were not read: the recordings folder is not readable</div>"
    )
