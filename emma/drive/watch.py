"""The link to the drives, watched at every tick: each check that fails names the cause
and, where there is one, the joint.

`DriveWatch.check` reads one tick's feedback against what was sent and returns the first
problem found, or None. Its kinds: `link` (no feedback, or none fresh for
`feedback_timeout_s`; the link says it is down) — the state says "DRIVE LINK LOST" and
motion is refused until the link is back and a reset is made; and `drive` (a sequence gap
or a setpoint acknowledged that was never sent, a drive's fault word, the drive controller
stopping the arm by itself, a measured angle outside its limits, coupled joints that
disagree, a following error). Every one stops the arm and latches a fault.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Literal

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import INDEPENDENT_OF_JOINT, JOINT_NAMES
from emma.drive.link import Feedback, describe_fault

LINK_LOST = "DRIVE LINK LOST"
"""How every link fault begins (the UI shows it; the API refuses motion with 503)."""

_GROUPS = [
    [j for j, k in enumerate(INDEPENDENT_OF_JOINT) if k == independent]
    for independent in sorted(set(INDEPENDENT_OF_JOINT))
]
_COUPLED = [group for group in _GROUPS if len(group) > 1]


@dataclass(frozen=True)
class DriveProblem:
    """What the watch found: its kind, and the fault's text (which names the joint)."""

    kind: Literal["link", "drive"]
    text: str


@dataclass(frozen=True)
class WatchSettings:
    """The watch's bounds.

    feedback_timeout_s: no fresh feedback (the drive controller's counter did not advance)
        for this long: the link is lost.
    following_error_rad: measured against commanded beyond this on any joint: fault.
    limit_tolerance_rad: a measured angle beyond its joint limit by more than this: fault.
    coupling_tolerance_rad: coupled joints (a stage's pitches, its yaws, the two jaws)
        measured further apart than this: fault.
    """

    feedback_timeout_s: float = 0.035
    following_error_rad: float = math.radians(5.0)
    limit_tolerance_rad: float = math.radians(0.5)
    coupling_tolerance_rad: float = math.radians(1.0)


def seq_diff(a: int, b: int) -> int:
    """How far sequence number `b` is ahead of `a`, modulo 2**32 (UInt32 wraps)."""
    return (b - a) % 2**32


class DriveWatch:
    """Checks each feedback against the setpoints sent and the model's limits."""

    def __init__(self, model: Model, settings: WatchSettings) -> None:
        self.settings = settings
        self._lower = model.lower - settings.limit_tolerance_rad
        self._upper = model.upper + settings.limit_tolerance_rad
        self._sent: OrderedDict[int, np.ndarray] = OrderedDict()
        self._last_sent: int | None = None
        self._counter: int | None = None
        self._fresh_at: float | None = None
        self._gaps: int | None = None
        self._echo: int | None = None
        self._lost = False  # the link was lost: the next fresh report starts the counts
        self._report: Feedback | None = None
        self._rearmed: int | None = None
        self._rearm_pending = False
        self.following_error = np.zeros(len(JOINT_NAMES))
        """The last following error per joint (rad), measured minus commanded."""

    def sent(self, seq: int, q: np.ndarray, now: float, *, enable: bool = True) -> None:
        """A setpoint went out (kept for the following error of its acknowledgement)."""
        self._sent[seq] = q
        if enable and self._rearm_pending:
            self._rearm_pending = False
            self._rearmed = seq
        self._last_sent = seq
        while len(self._sent) > 64:
            self._sent.popitem(last=False)
        if self._fresh_at is None:
            self._fresh_at = now  # the first feedback is awaited from the first setpoint

    def acknowledged(self, feedback: Feedback) -> bool:
        """The feedback acknowledges a setpoint that this station sent."""
        return feedback.seq_echo in self._sent

    def check(self, feedback: Feedback | None, link: str | None, now: float) -> DriveProblem | None:
        """The first problem of this tick's feedback, or None."""
        if link is not None:
            self._lost = True
            return DriveProblem("link", f"{LINK_LOST}: {link}")
        fresh = feedback is not None and (
            feedback.counter != self._counter
            # After a loss, a new report is fresh even if a restarted counter met the old.
            or (self._lost and feedback is not self._report)
        )
        self._report = feedback
        if fresh:
            assert feedback is not None
            self._counter = feedback.counter
            self._fresh_at = now
            if self._lost:  # back after a loss: the sequence and gaps count from here
                self._lost = False
                self._gaps = self._echo = None
        stale = None if self._fresh_at is None else now - self._fresh_at
        timeout = self.settings.feedback_timeout_s
        if stale is not None and stale > timeout + 1e-9:
            what = (
                "no feedback from the drive controller"
                if feedback is None
                else f"the drive controller's counter stayed at {feedback.counter}"
            )
            return DriveProblem(
                "link",
                f"{LINK_LOST}: {what} for {stale * 1000:.0f} ms (the limit is "
                f"{timeout * 1000:.0f} ms)",
            )
        if feedback is None:
            return None
        problem = self._sequence(feedback)
        if problem is not None or not self._after_rearm(feedback):
            return problem
        return self._drives(feedback) or self._angles(feedback)

    def rearm(self) -> None:
        """After a reset: the drives' faults count again from the report that acknowledges
        the first setpoint sent enabled after it (the reports before show the drives as
        they were before the reset)."""
        self._rearm_pending = True
        self._rearmed = None

    def _after_rearm(self, feedback: Feedback) -> bool:
        if self._rearm_pending:
            return False
        if self._rearmed is None:
            return True
        if seq_diff(self._rearmed, feedback.seq_echo) < 2**31:
            self._rearmed = None
            return True
        return False

    def _sequence(self, feedback: Feedback) -> DriveProblem | None:
        echo, gaps = feedback.seq_echo, feedback.gaps
        previous_echo, previous_gaps = self._echo, self._gaps
        self._echo, self._gaps = echo, gaps
        if previous_echo is None:
            # The counts start from the first report that acknowledges one of ours (before
            # it, the drive controller may still echo another station's last setpoint).
            if echo not in self._sent:
                self._echo = None
            return None
        if echo != previous_echo and echo not in self._sent:
            return DriveProblem(
                "drive",
                f"sequence error: the drive controller acknowledged setpoint {echo}, "
                f"which the station did not send (its last was {self._last_sent})",
            )
        if 0 < seq_diff(echo, previous_echo) < 2**31:
            return DriveProblem(
                "drive",
                f"sequence error: the drive controller's acknowledged setpoint went back "
                f"from {previous_echo} to {echo}",
            )
        if previous_gaps is not None and gaps > previous_gaps:
            return DriveProblem(
                "drive",
                f"sequence gap: the drive controller found {gaps - previous_gaps} "
                "setpoint(s) missing",
            )
        return None

    def _drives(self, feedback: Feedback) -> DriveProblem | None:
        faulted = np.flatnonzero(feedback.fault)
        if faulted.size:
            joint = int(faulted[0])
            others = f" (and {faulted.size - 1} more)" if faulted.size > 1 else ""
            return DriveProblem(
                "drive",
                f"drive fault on {JOINT_NAMES[joint]}: "
                f"{describe_fault(int(feedback.fault[joint]))}{others}",
            )
        if feedback.stopped_why:
            return DriveProblem(
                "drive", f"the drive controller stopped the arm by itself: {feedback.stopped_why}"
            )
        return None

    def _angles(self, feedback: Feedback) -> DriveProblem | None:
        q = feedback.q
        commanded = self._sent.get(feedback.seq_echo)
        if commanded is not None:
            self.following_error = q - commanded
        outside = np.flatnonzero((q < self._lower) | (q > self._upper))
        if outside.size:
            j = int(outside[0])
            tolerance = self.settings.limit_tolerance_rad
            return DriveProblem(
                "drive",
                f"{JOINT_NAMES[j]} measured at {math.degrees(q[j]):.2f} deg, outside its "
                f"limits [{math.degrees(self._lower[j] + tolerance):.2f}, "
                f"{math.degrees(self._upper[j] - tolerance):.2f}] deg",
            )
        for group in _COUPLED:
            spread = q[group] - q[group[0]]
            worst = int(np.argmax(np.abs(spread)))
            if abs(spread[worst]) > self.settings.coupling_tolerance_rad:
                return DriveProblem(
                    "drive",
                    f"coupling broken: {JOINT_NAMES[group[worst]]} measures "
                    f"{math.degrees(spread[worst]):+.2f} deg from {JOINT_NAMES[group[0]]} "
                    f"(coupled joints must agree within "
                    f"{math.degrees(self.settings.coupling_tolerance_rad):.2f} deg)",
                )
        if commanded is None:
            return None
        error = np.abs(self.following_error)
        worst = int(np.argmax(error))
        if error[worst] > self.settings.following_error_rad:
            return DriveProblem(
                "drive",
                f"following error: {JOINT_NAMES[worst]} is {math.degrees(error[worst]):.2f} "
                f"deg from its command (limit "
                f"{math.degrees(self.settings.following_error_rad):.2f} deg)",
            )
        return None
