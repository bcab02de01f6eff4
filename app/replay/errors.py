"""What the replay cannot do, in words that say what was wrong and what is allowed."""

from __future__ import annotations


class ReplayError(Exception):
    """Base of the replay's errors: `emma replay` prints the message and exits with 2."""


class NotARecordingError(ReplayError):
    """The file is missing, unreadable, or not an MCAP file."""


class NoStatesError(ReplayError):
    """An MCAP file without one controller state on `/emma/state`: nothing to replay."""


class PortInUseError(ReplayError):
    """The port asked for is taken (viser would silently take the next one)."""


__all__ = ["NoStatesError", "NotARecordingError", "PortInUseError", "ReplayError"]
