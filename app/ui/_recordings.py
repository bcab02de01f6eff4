"""The Recordings folder of an engineer's (or an admin's) panel: the flight recordings,
newest first, each with a link that opens its replay in a new tab (`/replay/<name>`: the
recording's 3-D scene, read-only, with a timeline) and one that downloads it.

The list is read when the folder is built and on Refresh, by `read` (the station runs it
in a worker process: a file without a summary is read through), never on the UI's own
thread.
"""

from __future__ import annotations

import html
import threading
from collections.abc import Callable, Sequence
from datetime import UTC
from typing import TYPE_CHECKING, Any
from urllib.parse import quote

import viser

from app.api.routes.recordings import recording_url
from app.ui._panel import _assign_content

if TYPE_CHECKING:
    from app.recorder.read import FileSummary

FOLDER_LABEL = "Recordings"
REFRESH_LABEL = "Refresh recordings"
REPLAY_LABEL = "Replay"
DOWNLOAD_LABEL = "Download"
LISTED = 20
"""Recordings shown at most (the newest); the REST list has them all."""
REPLAY_PREFIX = "/replay/"


def replay_url(name: str) -> str:
    """Where recording `name`'s replay opens (a page of the station: `app.ui._gateway`)."""
    return REPLAY_PREFIX + quote(name)


def recordings_html(files: Sequence[FileSummary]) -> str:
    """The recordings `files` (oldest first, as `summaries` gives them), newest first:
    name, start (UTC), duration, size, "cut short" if not closed cleanly, and the replay
    and download links."""
    if not files:
        return (
            '<div style="font-size:13px">No recording yet: the flight recorder writes one '
            "while the station runs.</div>"
        )
    rows = [_row(f) for f in list(reversed(files))[:LISTED]]
    if len(files) > LISTED:
        rows.append(
            f'<div style="font-size:12px">and {len(files) - LISTED} older ones '
            "(GET /api/v1/recordings lists them all)</div>"
        )
    return '<div style="font-size:13px;line-height:1.35">' + "".join(rows) + "</div>"


def _row(f: FileSummary) -> str:
    name = html.escape(f.name)
    start = f.start
    facts = [
        "no message" if start is None else start.astimezone(UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        duration_words(f),
        size_words(f.bytes),
    ]
    if not f.complete:
        facts.append("<b>cut short</b>")
    return (
        f'<div style="margin:0 0 8px 0" data-emma-recording="{name}">'
        f"<code>{name}</code><br>{' · '.join(x for x in facts if x)}<br>"
        f'<a href="{replay_url(f.name)}" target="_blank" rel="noopener">{REPLAY_LABEL}</a>'
        f' · <a href="{recording_url(quote(f.name))}" download="{name}">{DOWNLOAD_LABEL}</a>'
        "</div>"
    )


def duration_words(f: FileSummary) -> str:
    """How long a recording runs, from its first message to its last: "1 h 02 min",
    "12 min 30 s", "4.2 s" ("" when it holds no message)."""
    if f.start is None or f.end is None:
        return ""
    seconds = (f.end - f.start).total_seconds()
    if seconds < 60.0:
        return f"{seconds:.1f} s"
    minutes, s = divmod(round(seconds), 60)
    if minutes < 60:
        return f"{minutes} min {s:02d} s"
    return f"{minutes // 60} h {minutes % 60:02d} min"


def size_words(size_bytes: int) -> str:
    """A file's size: "820 kB", "45.2 MB", "1.20 GB"."""
    if size_bytes < 1e6:
        return f"{size_bytes / 1e3:.0f} kB"
    if size_bytes < 1e9:
        return f"{size_bytes / 1e6:.1f} MB"
    return f"{size_bytes / 1e9:.2f} GB"


class RecordingsPanel:
    """The Recordings folder of one browser (see the module's docstring).

    read: the recordings, oldest first (`app.recorder.read.summaries` of the station's
    folder, through its worker lane); it may take seconds, and raise (shown in words).
    """

    def __init__(
        self, client: viser.ClientHandle, read: Callable[[], list[FileSummary]], *, order: float
    ) -> None:
        self._read = read
        self._reading = threading.Lock()
        gui = client.gui
        with gui.add_folder(FOLDER_LABEL, order=order, expand_by_default=False):
            self.text = gui.add_html('<div style="font-size:13px">Reading the recordings…</div>')
            self.refresh_button = gui.add_button(
                REFRESH_LABEL,
                icon=viser.Icon.REFRESH,
                hint="Read the recordings folder again",
            )
        self.refresh_button.on_click(self._clicked)

    def _clicked(self, event: Any) -> None:
        self.refresh()

    def refresh(self) -> None:
        """Read the recordings and show them (a refresh while one reads is skipped)."""
        if not self._reading.acquire(blocking=False):
            return
        self.refresh_button.disabled = True
        try:
            try:
                content = recordings_html(self._read())
            except Exception as error:  # the lane's refusals and a folder's errors say why
                why = html.escape(str(error) or type(error).__name__)
                content = f'<div style="font-size:13px">The recordings were not read: {why}</div>'
            _assign_content(self.text, content)
        finally:
            self.refresh_button.disabled = False
            self._reading.release()
