"""One operator at a time, with requests: a watcher asks, the holder hands over or declines.

The controller keeps who holds control (`claim_operator`, `release_operator`, `operator`);
this module adds only the requests between browsers. A request is addressed to the holder
of the moment: it lapses when that holder lets go in any other way (release with nobody
asking, disconnect, watchdog), so control that frees itself is free for anyone to take.
"""

from __future__ import annotations

import threading
from typing import NamedTuple, Protocol


class OperatorRule(Protocol):
    """The controller's side of the rule (`emma.control.controller.Controller` has it)."""

    @property
    def operator(self) -> str | None: ...
    def claim_operator(self, client_id: str) -> bool: ...
    def release_operator(self, client_id: str) -> object: ...


class Handover(NamedTuple):
    """What a release did: `to` the requester now holding control, or None (nobody)."""

    to: str | None


class ControlRequests:
    """The requests for control of the browsers, oldest first; thread-safe.

    Ids are operator ids (`browser-<n>`). Each method returns None when done, or a
    sentence that says why not (shown to the user).
    """

    def __init__(self, rule: OperatorRule) -> None:
        self._rule = rule
        self._lock = threading.Lock()
        self._asked: dict[str, str] = {}
        """requester -> the holder it asked (insertion order: oldest first)."""

    def take(self, me: str) -> str | None:
        """Take free control, or ask the holder for it."""
        with self._lock:
            self._drop_lapsed()
            holder = self._rule.operator
            if holder == me:
                return None
            if holder is None:
                if self._rule.claim_operator(me):
                    return None
                holder = self._rule.operator
                if holder is None:
                    return "Control could not be taken; try again."
            self._asked.setdefault(me, holder)
            return None

    def withdraw(self, me: str) -> None:
        """`me` no longer asks for control."""
        with self._lock:
            self._asked.pop(me, None)

    def decline(self, me: str) -> str | None:
        """The holder `me` turns every request down."""
        with self._lock:
            if self._rule.operator != me:
                return "Only the browser that holds control can decline a request."
            for requester in [r for r, holder in self._asked.items() if holder == me]:
                del self._asked[requester]
            return None

    def release(self, me: str) -> Handover:
        """The holder `me` lets go; the oldest requester, if any, takes over at once."""
        with self._lock:
            if self._rule.operator != me:
                return Handover(None)
            waiting = [r for r, holder in self._asked.items() if holder == me]
            self._rule.release_operator(me)
            for requester in waiting:
                del self._asked[requester]
                if self._rule.claim_operator(requester):
                    self._drop_lapsed()
                    return Handover(requester)
            self._drop_lapsed()
            return Handover(None)

    def forget(self, client: str) -> None:
        """`client` disconnected: its own request lapses (its control is the controller's
        business: `operator_disconnected`)."""
        with self._lock:
            self._asked.pop(client, None)
            self._drop_lapsed()

    def asking(self) -> tuple[str, ...]:
        """Who asks the present holder for control, oldest first."""
        with self._lock:
            self._drop_lapsed()
            return tuple(self._asked)

    def _drop_lapsed(self) -> None:
        holder = self._rule.operator
        for requester in [r for r, asked in self._asked.items() if asked != holder]:
            del self._asked[requester]
