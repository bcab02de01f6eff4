"""Servo jogs in the audit trail: one record per jog, not one per message.

A jog pad sends a servo command 20 to 60 times a second while it is held. Every message is
checked (the sender's rights as they stand now, the role, control), but the trail gets:

- `requested`, written ahead (stored before the jog's first message reaches the
  controller: a trail that cannot take it refuses the jog, and nothing moves);
- one `accepted` record when the jog ends: where it began and ended, how far the TCP
  travelled, for how long, how many messages, and why it ended (let go, the dead-man, a
  stop, a new target);
- a `refused` record once per sender and reason (a stream refused for the same reason
  is one refusal, not sixty a second).

`JogLog.saw` reads the controller's published states (`ServoState`) to learn how each jog
ended; a jog whose end no state showed (its sender's next jog came first) is recorded with
what the last state said.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

from app.access.audit import AuditTrail, Source
from app.access.roles import Identity
from emma.control.state import ControllerState, ServoState


@dataclass
class _Jog:
    sender: str
    actor: Identity
    source: Source
    request: int
    last: ServoState | None = None


class JogLog:
    """Who runs which jog, and its one record in `audit`."""

    def __init__(self, audit: AuditTrail) -> None:
        self._audit = audit
        self._lock = threading.Lock()
        self._by_sender: dict[str, int | None] = {}  # sender -> its jog (None: starting)
        self._jogs: dict[int, _Jog] = {}
        self._starting: dict[str, tuple[Identity, Source, int]] = {}
        self._refused: dict[str, str] = {}

    def running(self, sender: str) -> bool:
        """`sender` has a jog that has not ended yet."""
        with self._lock:
            return sender in self._by_sender

    def start(self, sender: str, actor: Identity, source: Source, params: dict[str, Any]) -> None:
        """Write the jog's `requested` record ahead (`AuditUnavailableError` when the trail
        cannot take it: the jog is refused)."""
        request = self._audit.append("servo", actor, source, params, outcome="requested")
        with self._lock:
            self._by_sender[sender] = None
            self._starting[sender] = (actor, source, request)
            self._refused.pop(sender, None)

    def started(self, sender: str, jog: int) -> None:
        """The controller runs `sender`'s commands as jog number `jog`."""
        with self._lock:
            starting = self._starting.pop(sender, None)
            if starting is not None and jog > 0:
                actor, source, request = starting
                self._jogs[jog] = _Jog(sender, actor, source, request)
                self._by_sender[sender] = jog
            elif starting is not None:
                self._by_sender.pop(sender, None)
            self._refused.pop(sender, None)

    def refused(
        self,
        sender: str,
        actor: Identity,
        source: Source,
        params: dict[str, Any],
        why: str,
    ) -> None:
        """A command of `sender` refused: recorded once per reason in a row."""
        with self._lock:
            starting = self._starting.pop(sender, None)
            if starting is not None:
                self._by_sender.pop(sender, None)
                params = {**params, "request": starting[2]}
            elif self._refused.get(sender) == why:
                return
            self._refused[sender] = why
        self._audit.record("servo", actor, source, params, outcome="refused", reason=why)

    def saw(self, state: ControllerState) -> None:
        """A published state: a jog that has ended gets its record."""
        servo = state.servo
        if servo is None:
            return
        done: list[tuple[_Jog, ServoState, str | None]] = []
        with self._lock:
            jog = self._jogs.get(servo.jog)
            if jog is not None:
                jog.last = servo
                if servo.ended is not None:
                    done.append((jog, servo, None))
                    del self._jogs[servo.jog]
            for number in [n for n in self._jogs if n < servo.jog]:
                earlier = self._jogs.pop(number)
                if earlier.last is not None:
                    done.append((earlier, earlier.last, "a later jog began"))
            for finished, last, _ in done:
                if self._by_sender.get(finished.sender) == last.jog:
                    del self._by_sender[finished.sender]
        for finished, last, note in done:
            summary = _summary(finished, last, note)
            self._audit.record("servo", finished.actor, finished.source, summary)


def _summary(jog: _Jog, state: ServoState, note: str | None) -> dict[str, Any]:
    """A jog's one record: where, how far, how long, why it ended."""
    ended = state.ended or note or "unknown"
    duration = None if state.ended_s is None else state.ended_s - state.started_s
    return {
        "request": jog.request,
        "jog": state.jog,
        "frame": state.frame,
        "start_ft": [round(float(v), 4) for v in state.start_ft],
        "end_ft": [round(float(v), 4) for v in state.tcp_ft],
        "travelled_ft": round(float(state.travelled_ft), 4),
        "duration_s": None if duration is None else round(duration, 3),
        "messages": state.messages,
        "ended": ended,
    }


__all__ = ["JogLog"]
