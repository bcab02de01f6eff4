"""The controller's watchdogs: the operator who holds control, and the link to the station.

The operator rule: one browser at a time holds control (`claim`); motion commands from
anyone else are refused (`require`: `ControlHeldError`, the API's 409), the e-stop never
is. The holder's browser must send a heartbeat at least every `operator_timeout_s`, or
`operator_silent` names the loss and control is released.

The link: `link_heartbeat` is the station's side of a process boundary; with
`link_timeout_s` set, a link silent that long while the arm may move is a loss, and so is
a `link_lost` the station reports. Either releases control (the holder's browser spoke
through the station). Heartbeats and `link_lost` take no lock: a single attribute is set.

The controller acts on a loss (a controlled stop); the watchdogs only say when and why.
"""

from __future__ import annotations

from emma.control.clock import Clock
from emma.errors import ControlHeldError


class Watchdogs:
    """Who holds control, and when the holder and the station were last heard from."""

    def __init__(
        self, clock: Clock, operator_timeout_s: float, link_timeout_s: float | None
    ) -> None:
        self._clock = clock
        self.operator_timeout_s = operator_timeout_s
        self.link_timeout_s = link_timeout_s
        self.operator: str | None = None
        """The id of the browser that holds control, or None."""
        self._operator_seen = 0.0
        self._link_seen = clock.now()
        self._link_note: str | None = None  # a link loss the next check reports

    # ------------------------------------------------------------------ the operator

    def claim(self, client_id: str) -> bool:
        """Control for `client_id`; False while another client holds it."""
        if self.operator not in (None, client_id):
            return False
        self.operator = client_id
        self._operator_seen = self._clock.now()
        return True

    def release(self, client_id: str) -> None:
        """Control given back by its holder (ignored from others)."""
        if self.operator == client_id:
            self.operator = None

    def heartbeat(self, client_id: str) -> None:
        """The holder's browser is alive; from others it is ignored."""
        if self.operator == client_id:
            self._operator_seen = self._clock.now()

    def disconnected(self, client_id: str) -> bool:
        """The browser `client_id` is gone: True (and control released) if it held it."""
        if self.operator != client_id:
            return False
        self.operator = None
        return True

    def require(self, client_id: str | None) -> None:
        """A motion command from `client_id` (None: the REST API) may go on; raises
        `ControlHeldError` while another browser holds control. The holder's command
        counts as its heartbeat."""
        if self.operator is not None and client_id != self.operator:
            raise ControlHeldError(
                f"operator {self.operator} holds control; motion commands from "
                f"{client_id or 'the REST API'} are refused until they release it "
                "(the e-stop is always accepted)"
            )
        if client_id is not None and client_id == self.operator:
            self._operator_seen = self._clock.now()

    def operator_silent(self, now: float) -> str | None:
        """The loss of a holder silent for more than `operator_timeout_s` (control is
        released), or None."""
        if self.operator is None or now - self._operator_seen <= self.operator_timeout_s:
            return None
        silent = now - self._operator_seen
        reason = f"operator lost: {self.operator} silent for {silent:.2f} s"
        self.operator = None
        return reason

    # ------------------------------------------------------------------ the link

    def link_heartbeat(self) -> None:
        """The station on the other side of a process boundary is alive (no lock taken)."""
        self._link_seen = self._clock.now()

    def link_lost(self, reason: str) -> None:
        """The station is known to be gone: the next `link_silent` reports it."""
        self._link_note = reason

    def link_silent(self, now: float, *, moving: bool) -> str | None:
        """The link's loss, reported or timed out while the arm may move (control is then
        released), or None."""
        note, self._link_note = self._link_note, None
        timeout = self.link_timeout_s
        silent = now - self._link_seen
        if note is None and timeout is not None and silent > timeout and moving:
            note = f"link lost: the station was silent for {silent:.2f} s"
        if note is not None:
            self.operator = None
        return note
