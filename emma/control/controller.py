"""The controller: modes, stops, the fixed-rate loop and the state it publishes.

    c = Controller(model, ik, clock=FakeClock())     # tests; the station uses the real clock
    c.set_mode("teleop")
    c.set_joint_targets(q11)                         # rad, the 11 independent joints
    c.run_ticks(50)                                  # one second at 50 Hz, instantly
    c.state.q_measured                               # (20,) rad

Every tick: the mode asks for a velocity of the 11 independent joints (teleop: slew
towards the joint targets, or the jog velocity; robotic: the next point of the path; stopped:
none), the limiter (`emma.motion.limiter`) makes it safe, the plant (`emma.control.plant`)
follows the commanded angles and reports where the joints are, and a frozen
`ControllerState` goes to every subscriber. The commanded state is continuous across every
mode switch and stop: a new mode starts from where the arm is, at its velocity, and slows it
to what it asks.

Stops: `estop` latches (decelerate at the acceleration limits, hold, `reset` clears it and
does not restart motion); a following-error fault latches likewise; a jog stream with no
update for `jog_timeout_s` is held; the browser that holds control (`claim_operator`) must
send `operator_heartbeat` at least every `operator_timeout_s`, or the arm makes a controlled
stop. While a browser holds control, motion commands must carry its id (`client_id`); others
get `ControlHeldError` (the API's 409). The e-stop is accepted from anyone.

What never waits: `estop` takes no lock (it leaves a request that the next tick latches
before anything else), and the tick never plans. A robotic target is solved and its path
planned on the caller's thread, outside the lock; the plan is installed only if nothing
came in between (an e-stop, a mode change, a newer target, a reset or a stop of any kind
make it stale: it is dropped, and the caller gets `StalePlanError`). The other commands take
the lock for a few microseconds. A subscriber's callback runs on its own thread and only
ever sees the latest state.

Tick health: each state carries the period achieved since the previous tick, the count of
late ticks (a period above `late_tick_s`, logged) and of missed ones (skipped, never caught
up in a burst), and the worst tick computing time since start. `link_heartbeat` is the
station's side of a process boundary: with `link_timeout_s` set, a link silent that long
while the arm may move makes a controlled stop.

The parts: `Controller` (this module: the loop, the operator rule, teleop and the stops'
commands, resets and table changes) is `Robotic` (`emma.control.robotic`: targets,
sweeps and tasks) and `Ticking` (`emma.control.tick`: one tick) over `ControllerBase`
(`emma.control.base`: the state, the checks every command makes, the published state);
the e-stop latch is `emma.control.stops`, the watchdogs `emma.control.watchdogs`, tick
health `emma.control.health`; settings and the state are in `emma.control.state`.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from emma.arm.clearance import clearance as clearance_of
from emma.arm.clearance import surface_name
from emma.arm.model import Model
from emma.arm.spec import LINK_NAMES, N_INDEPENDENT
from emma.control.clock import Clock
from emma.control.health import TickTiming
from emma.control.mailbox import Mailbox
from emma.errors import (
    CancelledCommandError,
    CommandError,
    ConfigurationError,
    ControlHeldError,
    DriveLinkError,
    ModeError,
    OutOfWorkspaceError,
    StalePlanError,
)
from emma.motion.limiter import Limiter
from emma.motion.planning import TaskState

if TYPE_CHECKING:
    from emma.ik.table_ik import TableIK

from emma.control.robotic import Robotic
from emma.control.state import (
    HOME_Q11_DEG,
    MIN_SPEED_SCALE,
    MODES,
    ControllerSettings,
    ControllerState,
    Mode,
    at_rest,
    home_q,
)
from emma.control.tick import Ticking

log = logging.getLogger(__name__)


class Controller(Robotic, Ticking):
    """Modes, stops, limiter and plant at a fixed rate.

    model: the robot. ik: the table IK for robotic mode (None: robotic targets are refused).
    clock: time source (default `RealClock`; tests pass `FakeClock`).
    rate_hz: tick rate (default 50 Hz); dt = 1 / rate_hz is used for every tick.
    plant: the drives (default `SimulatedPlant` with `settings.plant_lag_s`).
    settings: speeds, time-outs, limiter settings. initial_q: (20,) rad start (default home).
    estop_reason: start with the e-stop latched for this reason (a restart after a loss).
    planner: plans a robotic target (default `PathFollower.plan`; tests slow it down).
    planning: where plans are made (default `LocalPlanning(planner)`: the caller's thread;
    the controller process makes them in a planner process of their own).
    """

    # ------------------------------------------------------------------ life cycle

    def start(self) -> None:
        """Run the loop in its own thread at `rate_hz` (idempotent)."""
        with self._lock:
            if self._thread is not None and self._thread.is_alive():
                return
            self._halt.clear()
            self._thread = threading.Thread(
                target=self.run, args=(self._halt,), name="emma-controller", daemon=True
            )
            self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the loop thread (the arm is held where it is commanded)."""
        self._halt.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=timeout_s)
        self._thread = None
        for mailbox in list(self._mailboxes):
            mailbox.close()
        self._mailboxes.clear()

    def close(self) -> None:
        """Stop the loop thread and let go of the drives' link."""
        self.stop()
        self._drive.close()

    @property
    def running(self) -> bool:
        """True while the loop thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def run(
        self,
        halt: threading.Event,
        *,
        before_tick: Callable[[], object] | None = None,
        after_tick: Callable[[ControllerState], object] | None = None,
    ) -> None:
        """The fixed-rate loop, in the calling thread, until `halt` is set.

        before_tick: called at each tick's time, before the tick (a process host reads its
        e-stop and heartbeat inputs there). after_tick: called with each published state.
        A tick that raises latches a fault and the loop goes on holding the arm.
        """
        failures = 0
        while not halt.is_set():
            self._clock.sleep_until(self._last_tick_time + self.dt)
            if halt.is_set():
                break
            try:
                if before_tick is not None:
                    before_tick()
                state = self.step()
                if after_tick is not None:
                    after_tick(state)
                self.after_step()
                failures = 0
            except Exception as error:  # the loop must keep holding the arm
                failures += 1
                log.exception("controller tick failed")
                with self._lock:
                    self._stops.latch_fault(f"internal error: {error}")
                    self._mode = "stopped"
                    self._epoch += 1
                    self._last_tick_time = self._clock.now()
                if failures > 10:
                    log.error("controller stopped after repeated failures")
                    break
            if self._clock.now() - self._last_tick_time > self.dt:
                # Ticks that were missed are skipped, not caught up in a burst.
                self._last_tick_time = self._clock.now() - self.dt

    def run_ticks(self, n: int) -> ControllerState:
        """Run `n` ticks here, paced by the clock (instant with a `FakeClock`)."""
        for _ in range(int(n)):
            self._clock.sleep_until(self._last_tick_time + self.dt)
            self.step()
        return self._state

    def run_for(self, seconds: float) -> ControllerState:
        """Run ticks for `seconds` of clock time (rounded to whole ticks)."""
        return self.run_ticks(round(seconds * self.rate_hz))

    # ------------------------------------------------------------------ state

    @property
    def state(self) -> ControllerState:
        """The state published by the latest tick."""
        return self._state

    def subscribe(self, callback: Callable[[ControllerState], object]) -> Callable[[], None]:
        """Call `callback(state)` with published states on its own thread; returns
        `unsubscribe`. A slow callback skips states, it never holds up the loop."""
        mailbox: Mailbox[ControllerState] = Mailbox(callback)
        with self._lock:
            self._mailboxes.append(mailbox)
        mailbox.put(self._state)

        def unsubscribe() -> None:
            with self._lock:
                if mailbox in self._mailboxes:
                    self._mailboxes.remove(mailbox)
            mailbox.close()

        return unsubscribe

    def timing(self, since_tick: int = 0) -> TickTiming:
        """The last `TIMING_TICKS` ticks after `since_tick`: periods and computing times."""
        return self._health.timing(since_tick)

    @property
    def clock(self) -> Clock:
        """The clock the controller reads time from."""
        return self._clock

    @property
    def operator(self) -> str | None:
        """The id of the browser that holds control, or None."""
        return self._watchdogs.operator

    @property
    def ik(self) -> TableIK | None:
        """The table IK robotic mode uses."""
        return self._ik

    # ------------------------------------------------------------------ operator rule

    def claim_operator(self, client_id: str) -> bool:
        """Take control for `client_id`; False while another client holds it."""
        with self._lock:
            return self._watchdogs.claim(client_id)

    def release_operator(self, client_id: str) -> int:
        """Give control back (no stop: position targets persist). Ignored from non-holders."""
        with self._lock:
            self._watchdogs.release(client_id)
            return self._tick

    def operator_heartbeat(self, client_id: str) -> int:
        """The holder's browser is alive; from others it is ignored."""
        with self._lock:
            self._watchdogs.heartbeat(client_id)
            return self._tick

    def operator_disconnected(self, client_id: str, reason: str | None = None) -> int:
        """The holder's browser is gone (or its page fell silent: `reason` says how long):
        controlled stop and control released."""
        with self._lock:
            if self._watchdogs.disconnected(client_id):
                self._controlled_stop(reason or f"operator lost: {client_id} disconnected")
            return self._tick

    # ------------------------------------------------------------------ the link

    def link_heartbeat(self) -> None:
        """The station on the other side of a process boundary is alive (no lock taken)."""
        self._watchdogs.link_heartbeat()

    def link_lost(self, reason: str) -> None:
        """The station is known to be gone: the next tick makes a controlled stop and
        releases control (no lock taken)."""
        self._watchdogs.link_lost(reason)

    # ------------------------------------------------------------------ commands

    def set_mode(self, mode: str, *, client_id: str | None = None) -> int:
        """Switch to "robotic", "teleop" or "stopped" without a jump.

        The new mode starts from the commanded state: teleop targets the point where the
        present motion would stop, robotic holds until a target is set, stopped brakes.
        Returns the tick after which it holds (as every command does).
        """
        if mode not in MODES:
            raise CommandError(f"mode must be one of {', '.join(MODES)}; got {mode!r}")
        with self._lock:
            self._require_control(client_id)
            if mode != "stopped":
                self._require_unlatched(f"mode {mode!r}")
            if mode != self._mode:
                self._enter_mode(mode)
            return self._tick

    def set_joint_targets(self, q11: object, *, client_id: str | None = None) -> int:
        """Teleop targets for the 11 independent joints (rad): an (11,) array, or a mapping
        of joint names to angles (the others keep their targets). Clamped into the limits;
        they persist until changed. NaN or infinity: `NonFiniteError`, nothing changes."""
        with self._lock:
            self._require_control(client_id)
            self._require_mode("teleop", "joint targets")
            base = self._joint_targets if self._jog is None else self._q11
            targets = self._vector11(q11, "joint targets", base)
            self._joint_targets = np.clip(targets, self._limiter.lower, self._limiter.upper)
            self._jog = None
            self._rejected = None
            return self._tick

    def jog(self, dq11: object, *, client_id: str | None = None) -> int:
        """Teleop jog: velocities of the 11 independent joints (rad/s; an (11,) array or a
        mapping of names). Each call refreshes the stream; with no update for
        `jog_timeout_s` the arm decelerates and holds."""
        with self._lock:
            self._require_control(client_id)
            self._require_mode("teleop", "jog")
            self._jog = self._vector11(dq11, "jog velocities", np.zeros(N_INDEPENDENT))
            self._jog_time = self._clock.now()
            self._rejected = None
            return self._tick

    def set_speed_scale(self, scale: float, *, client_id: str | None = None) -> int:
        """The operator's speed scale, `MIN_SPEED_SCALE` <= scale <= 1: multiplies the TCP
        speed limit (robotic) and the joint speeds (teleop, jog)."""
        with self._lock:
            self._require_control(client_id)
            scale = float(scale)
            if not (math.isfinite(scale) and MIN_SPEED_SCALE <= scale <= 1.0):
                raise self._reject(
                    f"speed scale must be from {MIN_SPEED_SCALE:g} to 1; got {scale:g}"
                )
            self._speed_scale = scale
            return self._tick

    def estop(
        self,
        reason: str = "operator",
        *,
        client_id: str | None = None,
        received_s: float | None = None,
    ) -> int:
        """Latched software e-stop, accepted from anyone: decelerate at the acceleration
        limits, then hold until `reset`.

        Takes no lock and waits for nothing: the request is latched by the next tick, before
        anything else it does. received_s: when the request arrived (clock time; default
        now), kept in the state as `estop_received_s`. Returns the tick after which it was
        asked (the first state that shows it comes later: `ControllerState.estopped`).
        """
        who = f" by {client_id}" if client_id else ""
        when = self._clock.now() if received_s is None else float(received_s)
        self._stops.request(f"e-stop ({reason}){who}", when)
        return self._tick

    def reset(self, *, client_id: str | None = None) -> int:
        """Clear a latched e-stop or fault once the arm is at rest. Motion does not restart
        (the mode stays "stopped"); targets are re-seeded at where the arm is. After a fault
        the commanded angles are re-seeded at the measured ones."""
        with self._lock:
            self._require_control(client_id)
            if self._link_lost is not None:
                raise DriveLinkError(
                    f"reset is refused: {self._link_lost}; reset once the link is back"
                )
            if self._stops.pending:
                raise ModeError("an e-stop is being latched; reset once the arm is at rest")
            if not at_rest(self._dq11, self._dq_measured):
                raise ModeError(
                    "the arm is still stopping (the state says at_rest: false); reset once "
                    "it is at rest"
                )
            held = self._feedback is not None and not self._feedback.enabled
            if self._stops.fault is not None or held:
                # The drives stopped by themselves (or faulted): start again from where
                # they are, so that enabling them moves nothing.
                self._q11 = np.clip(
                    self._reduce(self._q_measured), self._limiter.lower, self._limiter.upper
                )
                self._margins = None
            self._epoch += 1
            self._stops.clear()
            self._drive_watch.rearm()
            self._joint_targets = self._q11.copy()
            self._target_ft = None
            self._follower = None
            return self._tick

    def set_ik(self, ik: TableIK | None, *, why_none: str | None = None) -> int:
        """Use another IK table (only when stopped and at rest). With `ik` None, robotic
        targets are refused, saying `why_none`."""
        with self._lock:
            self._require_at_rest("the IK table")
            self._epoch += 1
            self._ik = ik
            self._no_ik = why_none
            return self._tick

    def set_model(self, model: Model, ik: TableIK | None, *, why_none: str | None = None) -> int:
        """Run another world: `model` (the same arm and tank, other contents) with its IK
        table, or None (robotic targets refused, saying `why_none`), only when stopped at
        rest. The limiter is rebuilt on the new contents. Refused (`CommandError`, nothing
        changes) when the arm where it stands is nearer the new contents than the legal
        clearance: the model would then forbid every move out."""
        if model.arm != self.model.arm or model.tank.radius_ft != self.model.tank.radius_ft:
            raise ConfigurationError("set_model changes the tank's contents only, not the arm")
        with self._lock:
            self._require_at_rest("the world")
            c = clearance_of(model, self._expand(self._q11))
            legal = model.arm.tank_clearance_ft
            if float(c.tank_ft) < legal:
                link = LINK_NAMES[int(c.tank_link)]
                surface = surface_name(model.tank, int(c.tank_surface))
                raise self._reject(
                    f"the arm where it stands would be {float(c.tank_ft):.2f} ft from the "
                    f"{surface} ({link}; legal {legal:.2f} ft): the world is unchanged; "
                    "move the arm clear first, or place the object elsewhere"
                )
            self._epoch += 1
            self.model = model
            self._limiter = Limiter(model, self.dt, self.settings.limiter)
            self._margins = None
            self._ik = ik
            self._no_ik = why_none
            self._target_ft = None
            self._follower = None
            return self._tick

    def _require_at_rest(self, what: str) -> None:
        if self._mode != "stopped" or not at_rest(self._dq11, self._dq_measured):
            raise ModeError(f"{what} can change only when the arm is stopped at rest")


__all__ = [
    "HOME_Q11_DEG",
    "MODES",
    "CancelledCommandError",
    "CommandError",
    "ControlHeldError",
    "Controller",
    "ControllerSettings",
    "ControllerState",
    "Mode",
    "ModeError",
    "OutOfWorkspaceError",
    "StalePlanError",
    "TaskState",
    "TickTiming",
    "home_q",
]
