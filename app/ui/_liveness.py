"""The holder's page, watched: probed while the arm may move, and judged fairly.

While the arm moves (or may move without a new command: a path, a jog stream), the page
of the browser that holds control is probed (`app.ui._probe.LivenessProbe`: a round trip
through viser), and it is alive while its own silence (the time since its last answer,
less what the station itself ran late meanwhile: its threads, its event loops, measured by
`StationUi.lag`) stays under `operator_timeout_s`: the station heartbeats the controller
for it, and else stops the arm saying how long the page was silent. At rest nothing moves
until the page commands (a command is a heartbeat too), so a connected page counts as
alive: the probe's round trips cost the page a frame each.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

from app.ui._probe import LivenessProbe, ProbeTarget, viser_round_trip

if TYPE_CHECKING:
    from app.ui._server import StationUi

PROBE_PERIOD_S = 0.25
"""How often the holder's page is asked for a round trip (each answer is a heartbeat)."""
PROBE_SYNC_S = 0.1
"""How often the UI checks which page to probe, and sends the at-rest heartbeat."""
REST_BEFORE_UNPROBED_S = 0.5
"""The arm rests this long (no path, no jog) before the holder's page is no longer probed."""


class PageWatch:
    """The liveness of the holder's page, in a thread of its own (so that a slow scene
    update never delays the operator's watchdog). `probed`: the browser probed now."""

    def __init__(self, ui: StationUi) -> None:
        self._ui = ui
        self._probe: LivenessProbe | None = None
        self.probed: str | None = None
        self._answered = (time.monotonic(), 0.0)
        self._rest_since: float | None = None
        self._thread = threading.Thread(target=self._loop, name="emma-ui-probe", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def join(self, timeout_s: float) -> None:
        self._thread.join(timeout=timeout_s)

    def _loop(self) -> None:
        # While the arm moves (or may move without a new command: a path, a jog stream),
        # the holder's page is probed, and it is alive while its own silence (the time
        # since its last answer, less what the station itself ran late meanwhile: its
        # threads, its event loops) stays under operator_timeout_s: the station heartbeats
        # the controller for it, and else stops the arm saying how long the page was
        # silent. At rest nothing moves until the page commands (a command is a heartbeat
        # too), so a connected page counts as alive: the probe's round trips cost the page
        # a frame each, and a page drawn by software (no GPU) would otherwise draw all the
        # time.
        while not self._ui._stopping.wait(PROBE_SYNC_S):
            holder = self._ui._holder()
            connected = holder is not None and self._ui._session_of(holder) is not None
            want = holder if connected and self._motion_possible() else None
            if want != self.probed:
                self.probe_page(want)
            if connected and want is None and holder is not None:
                self._ui._controller.operator_heartbeat(holder)
            elif want is not None:
                self._judge(want)

    def page_silence_s(self) -> tuple[float, float]:
        """The probed page's own silence (s) and how late the station ran meanwhile (s)."""
        answered_at, late_then = self._answered
        excused = self._ui.lag.late_s - late_then
        return max(0.0, time.monotonic() - answered_at - excused), excused

    def _judge(self, me: str) -> None:
        silent, excused = self.page_silence_s()
        timeout = self._ui._station.settings.operator_timeout_s
        if silent < timeout:
            self._ui._controller.operator_heartbeat(me)
            return
        self._ui._controller.operator_disconnected(
            me,
            f"operator lost: {me} silent for {silent:.2f} s (the station's own "
            f"{excused:.2f} s late meanwhile not counted)",
        )

    def _motion_possible(self) -> bool:
        """Whether the arm moves or may move without a new command (with a short hold
        after it comes to rest, so that probing does not flap)."""
        state = self._ui._latest
        jogging = state.servo is not None and state.servo.active
        if not state.at_rest or state.path_ft is not None or state.jog is not None or jogging:
            self._rest_since = None
            return True
        now = time.monotonic()
        if self._rest_since is None:
            self._rest_since = now
        return now - self._rest_since < REST_BEFORE_UNPROBED_S

    def probe_page(self, me: str | None) -> None:
        """Probe the page of browser `me` (stop probing the previous one), or none."""
        with self._ui._lock:
            if self._probe is not None:
                self._probe.stop()
                self._probe = None
            self.probed = None
            session = next((s for s in self._ui._sessions.values() if s.me == me), None)
            if me is None or session is None:
                return
            round_trip: ProbeTarget | None = viser_round_trip(session.client)
            if round_trip is None:  # a viser without the round trip: connected counts
                round_trip = _connected_round_trip
            self.probed = me
            self._answered = (time.monotonic(), self._ui.lag.late_s)  # a full timeout to answer
            timeout_s = self._ui._station.settings.operator_timeout_s
            self._probe = LivenessProbe(
                round_trip,
                on_answer=lambda rtt_s: self._on_answer(me, rtt_s),
                period_s=min(PROBE_PERIOD_S, timeout_s / 4.0),
                # An answer that comes late because the station was late still counts.
                timeout_s=2.0 * timeout_s,
            )

    def _on_answer(self, me: str, rtt_s: float) -> None:
        self._answered = (time.monotonic(), self._ui.lag.late_s)
        self._ui._controller.operator_heartbeat(me)
        if self._ui.stats is not None:
            self._ui.stats.probe_rtt_s.append(rtt_s)


def _connected_round_trip(*, timeout_s: float) -> None:
    """The round trip of a viser without one: a connected page always answers (its
    disconnect still stops the arm at once, through `operator_disconnected`)."""
