"""One tick of the controller (`Ticking`, a part of `emma.control.controller.Controller`)."""

from __future__ import annotations

import logging
import time

import numpy as np

from emma.arm.spec import N_INDEPENDENT
from emma.control.base import ControllerBase
from emma.control.state import ControllerState
from emma.drive.link import Setpoint
from emma.motion.limiter import slew_velocity

log = logging.getLogger(__name__)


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
            if self._servo is not None:
                self._servo_tick(now, limited.dq11)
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
            error = self._exchange(now)
            state = self._build_state(
                now,
                (*notes, *limited.limits),
                self._dq_measured,
                error,
                started=started,
                period=period,
            )
            self._health.record(self._tick, period, state.tick_duration_s)
            self._state = state
            for mailbox in self._mailboxes:
                mailbox.put(state)
        return state

    def after_step(self) -> None:
        """The slack after a tick (its state published): what the next tick will most
        likely need is made ready (`ServoJog.prefetch`), so that its own time stays short.
        Changes no motion: the next tick computes the same, only sooner."""
        with self._lock:
            jog = self._servo
            if jog is not None and self._mode == "robotic" and self._margins is not None:
                now = self._last_tick_time + self.dt
                try:
                    jog.prefetch(self._q11, self._dq11, self._speed_scale, self._margins, now)
                except Exception:  # an optimisation: the tick computes it again itself
                    log.exception("the servo's prefetch failed; the next tick computes afresh")
                    jog.drop_plan()

    def _servo_tick(self, now: float, dq11: np.ndarray) -> None:
        """After the limiter: the jog's reference moves on; a jog let go (or lapsed) that
        has come to rest ends."""
        jog = self._servo
        assert jog is not None
        jog.advance(self._q11, dq11)
        ended = None
        if jog.at_rest(dq11) and not (jog.wish_ft_s(now).any() or jog.gripper_rate(now)):
            if jog.let_go:
                ended = "let go"
            else:
                timeout = self.settings.servo_timeout_s
                ended = f"no command for {timeout:g} s: the dead-man let go"
        self._servo_report(now, ended)
        if ended is not None:
            self._servo = None

    def _exchange(self, now: float) -> float:
        """This tick's setpoint to the drives and their feedback, watched; returns the
        largest following error (rad)."""
        q_commanded = self._expand(self._q11)
        self._seq = (self._seq + 1) % 2**32
        stops = self._stops
        setpoint = Setpoint(
            seq=self._seq,
            q=q_commanded,
            dq=self._expand(self._dq11),
            # Enabled once the drive controller has acknowledged one of this link's
            # setpoints (so that enabling is always a rising edge it sees), and while
            # nothing is latched.
            enable=self._drive_acked and stops.fault is None and stops.estop is None,
            estop=stops.estop is not None,
        )
        self._drive_watch.sent(self._seq, q_commanded, now, enable=setpoint.enable)
        feedback = self._drive.exchange(setpoint, self.dt)
        problem = self._drive_watch.check(feedback, self._drive.link(), now)
        if feedback is not None:
            self._feedback = feedback
            self._q_measured = np.asarray(feedback.q, dtype=float)
            self._dq_measured = np.asarray(feedback.dq, dtype=float)
        link_ok = problem is None or problem.kind != "link"
        self._drive_acked = (
            link_ok and feedback is not None and self._drive_watch.acknowledged(feedback)
        )
        if not link_ok:
            assert problem is not None
            self._link_lost = problem.text
        elif self._link_lost is not None and feedback is not None:
            self._resynchronise()
        if problem is not None and stops.fault is None:
            stops.latch_fault(problem.text)
            if self._mode != "stopped":
                self._enter_mode("stopped")
        return float(np.max(np.abs(self._drive_watch.following_error)))

    def _resynchronise(self) -> None:
        """The link is back: the commanded angles start again from the measured ones, at
        rest, and the fault stays latched until a reset (never a jump to the old command)."""
        self._link_lost = None
        limiter = self._limiter
        self._q11 = np.clip(self._reduce(self._q_measured), limiter.lower, limiter.upper)
        self._dq11 = np.zeros_like(self._q11)
        self._joint_targets = self._q11.copy()
        self._margins = None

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
        assert self._margins is not None
        if self._servo is not None:
            return self._servo.request(self._q11, self._dq11, self._speed_scale, self._margins, now)
        if self._follower is None:
            return zero, ()
        return self._follower.request(self._q11, self._dq11, self._speed_scale, self._margins)
