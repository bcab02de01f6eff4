"""The controller's stops: the latched e-stop, a latched fault, and why the arm stopped.

`request` is the e-stop's whole path from any thread: it appends to a deque and takes no
lock. The next tick `latch`es every request before anything else it does; the first
reason latched is the one kept (with when it arrived) until `clear`. A fault (a following
error, an internal error of the tick) latches likewise. `note` says why a controlled stop
was made (an operator or link loss); it is not latched and goes with the next mode.
While anything is latched, `require_unlatched` refuses motion (`ModeError`).
"""

from __future__ import annotations

from collections import deque

from emma.drive.watch import LINK_LOST
from emma.errors import DriveLinkError, ModeError


class Stops:
    """E-stop requests and the latched e-stop, the fault, and the last stop's note.

    estop_reason: start latched with this reason (a restart after a loss), at `now`.
    """

    def __init__(self, estop_reason: str | None, now: float) -> None:
        self._requests: deque[tuple[str, float]] = deque()
        self.estop: str | None = estop_reason
        """The latched e-stop's reason, or None."""
        self.estop_received: float | None = None if estop_reason is None else now
        """When the latched e-stop's request arrived (clock time), or None."""
        self.fault: str | None = None
        """The latched fault, or None."""
        self.note: str | None = None
        """Why the last controlled stop was made (not latched), or None."""

    def request(self, reason: str, received_s: float) -> None:
        """An e-stop, from any thread, with no lock: the next tick latches it."""
        self._requests.append((reason, received_s))

    @property
    def pending(self) -> bool:
        """An e-stop was asked for and the tick has not latched it yet."""
        return bool(self._requests)

    def latch(self) -> int:
        """Latch every request made since the last tick (the first reason is kept, if none
        was latched); returns how many there were."""
        count = 0
        while self._requests:
            reason, received = self._requests.popleft()
            if self.estop is None:
                self.estop, self.estop_received = reason, received
            count += 1
        return count

    def latch_fault(self, reason: str) -> None:
        """Latch a fault (the first one is kept until `clear`)."""
        self.fault = self.fault or reason

    def require_unlatched(self, action: str) -> None:
        """Raise `ModeError` if an e-stop (latched or asked for) or a fault holds the arm."""
        estopped = self.estop is not None or self.pending
        if self.fault is not None and self.fault.startswith(LINK_LOST) and not estopped:
            raise DriveLinkError(
                f"{action} is refused: {self.fault}; once the link is back, reset (the "
                "panel's Reset stop, or POST /api/v1/reset)"
            )
        if estopped or self.fault is not None:
            why = "the e-stop is latched" if estopped else f"fault: {self.fault}"
            raise ModeError(
                f"{action} is refused: {why}; reset first (the panel's Reset stop, or "
                "POST /api/v1/reset)"
            )

    def latched(self) -> list[str]:
        """The latched e-stop's and fault's reasons, e-stop first."""
        return [r for r in (self.estop, self.fault) if r is not None]

    def reasons(self) -> list[str]:
        """Why the arm is stopped, for the state: the e-stop, the fault, the note."""
        out = []
        if self.estop is not None:
            out.append(self.estop)
        if self.fault is not None:
            out.append(f"fault: {self.fault}")
        if self.note is not None:
            out.append(self.note)
        return out

    def clear(self) -> None:
        """Reset: the e-stop, the fault and the note are cleared (not pending requests)."""
        self.estop = None
        self.estop_received = None
        self.fault = None
        self.note = None
