"""One tick of the controller (`Ticking`, a part of `emma.control.controller.Controller`)."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from emma.arm.spec import JOINT_NAMES, N_INDEPENDENT
from emma.motion.limiter import slew_velocity

if TYPE_CHECKING:
    pass

from emma.control.base import ControllerBase
from emma.control.state import ControllerState


class Ticking(ControllerBase):
    """One tick (a part of `Controller`): latch the e-stop, watch the links, ask the mode
    for a velocity, limit it, drive the plant, check the following error, publish."""

    # ------------------------------------------------------------------ one tick

    def step(self) -> ControllerState:
        """One tick at `clock.now()`: request, limiter, plant, fault checks, publish."""
        started = time.perf_counter()
        with self._lock:
            now = self._clock.now()
            self._last_tick_time = now
            self._tick += 1
            # First of all: an e-stop asked for since the last tick.
            latched = self._stops.latch()
            if latched:
                if self._mode != "stopped":
                    self._enter_mode("stopped")
                self._epoch += latched
            period = self._health.period(now, self._tick)
            self._watch_links(now)
            if self._margins is None:
                self._margins = self._limiter.margins(self._q11)
            request, notes = self._request(now)
            limited = self._limiter.apply(self._q11, self._dq11, request, margins_now=self._margins)
            self._q11, self._dq11 = limited.q11, limited.dq11
            self._margins = limited.margins_ft
            if self._follower is not None:
                self._follower.advance(limited.q11)
                self._update_task()
            if self._follower is not None:
                if self._follower.arrived and not self._dq11.any():
                    self._follower = None  # arrived: hold there, the target stays shown
                elif self._follower.failure is not None or self._follower.stalled:
                    where = self._follower.progress_ft
                    self._rejected = self._follower.failure or (
                        f"path given up {where:.2f} ft along its "
                        f"{self._follower.length_ft:.2f} ft: the limits hold the arm there"
                    )
                    self._end_task(f"given up: {self._rejected}")
                    self._follower = None  # robotic mode holds: set another target
            q_commanded = self._expand(self._q11)
            previous = self._q_measured
            self._q_measured = np.asarray(self._plant.update(q_commanded, self.dt), dtype=float)
            dq_measured = (self._q_measured - previous) / self.dt
            self._dq_measured = dq_measured
            error = np.abs(q_commanded - self._q_measured)
            worst = int(np.argmax(error))
            if error[worst] > self.settings.following_error_rad and self._stops.fault is None:
                self._stops.latch_fault(
                    f"following error: {JOINT_NAMES[worst]} is "
                    f"{math.degrees(error[worst]):.2f} deg from its command (limit "
                    f"{math.degrees(self.settings.following_error_rad):.2f} deg)"
                )
                if self._mode != "stopped":
                    self._enter_mode("stopped")
            state = self._build_state(
                now,
                (*notes, *limited.limits),
                dq_measured,
                float(error[worst]),
                started=started,
                period=period,
            )
            self._health.record(self._tick, period, state.tick_duration_s)
            self._state = state
            for mailbox in self._mailboxes:
                mailbox.put(state)
        return state

    def _watch_links(self, now: float) -> None:
        """The operator's and the station's watchdogs: a controlled stop when silent."""
        lost = self._watchdogs.operator_silent(now)
        if lost is not None:
            self._controlled_stop(lost)
        lost = self._watchdogs.link_silent(now, moving=self._mode != "stopped")
        if lost is not None:
            self._controlled_stop(lost)

    def _request(self, now: float) -> tuple[np.ndarray, tuple[str, ...]]:
        """The velocity (11,) rad/s the mode asks for, and notes for the state."""
        zero = np.zeros(N_INDEPENDENT)
        if self._mode == "stopped":
            return zero, ()
        if self._mode == "teleop":
            if self._jog is not None:
                if now - self._jog_time > self.settings.jog_timeout_s:
                    return zero, ()
                v = self._jog.copy()
                ratio = float(np.max(np.abs(v) / self._speed_limits()))
                return (v / ratio if ratio > 1.0 else v), ()
            limiter = self._limiter
            v = slew_velocity(
                self._q11,
                self._joint_targets,
                self._speed_limits(),
                limiter.acceleration_limits,
                self.dt,
            )
            return v, ()
        if self._follower is None:
            return zero, ()
        assert self._margins is not None
        return self._follower.request(self._q11, self._dq11, self._speed_scale, self._margins)
