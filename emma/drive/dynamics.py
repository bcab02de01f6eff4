"""The drive controller that `emma drive-sim` plays: the arm's 20 drives, as a PLC beside
the tank runs them.

`DriveController` is pure computation on a clock that its caller gives (`now`, seconds):
`apply` takes a setpoint, `advance` moves the arm to `now`, `feedback` reports. Each drive
follows its setpoint as the station's simulated plant does (a first-order lag of `lag_s`),
saturated at its own top speed, and reads its angle through an encoder of
`encoder_counts` counts per turn. On its own it

- stops the arm when no fresh setpoint has come for `watchdog_s` (its watchdog): every
  joint ramps down at its deceleration and holds on its brake, and it says why;
- does the same on the e-stop flag, when the enable flag drops, and on a fault;
- leaves a stop only on an enable flag that rises again, and refuses (fault
  `ENABLE_FAR`) when that setpoint is far from where the joint is, rather than jump;
- faults a jammed joint (`OVER_TORQUE`) once it has not followed for `jam_s`.

Faults a test can inject: `drive_fault` (one drive reports a fault), `freeze_encoder`
(one encoder stops counting: the drive itself does not know), `jam` (one joint cannot
move), `release` (all three taken back). Coupled joints get equal setpoints from the
station and stay equal, unless one is jammed or frozen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import JOINT_NAMES, N_JOINTS
from emma.drive.link import FaultCode, Feedback, Setpoint, Status
from emma.drive.watch import seq_diff
from emma.errors import ConfigurationError

STANDSTILL_RAD_S = 1e-4
"""Slower than this, a joint stands still (its brake may close)."""


@dataclass(frozen=True)
class DriveSettings:
    """The drive controller's figures.

    watchdog_s: no fresh setpoint for this long: the arm is stopped by the drives.
    lag_s: each drive's time constant (the station's simulated plant's, by default).
    speed_factor: each drive's top speed, times the model's velocity limit.
    deceleration_factor: each drive's stopping ramp, times the model's acceleration limit.
    encoder_counts: encoder counts per turn (the measured angles' resolution).
    jam_s: a joint that does not follow for this long under full torque faults.
    enable_tolerance_rad: enabling with a setpoint further than this from the measured
        angle is refused (fault `ENABLE_FAR`).
    """

    watchdog_s: float = 0.1
    lag_s: float = 0.05
    speed_factor: float = 1.25
    deceleration_factor: float = 1.5
    encoder_counts: int = 2**18
    jam_s: float = 0.25
    enable_tolerance_rad: float = math.radians(1.0)

    def __post_init__(self) -> None:
        values = (
            self.watchdog_s,
            self.speed_factor,
            self.deceleration_factor,
            self.jam_s,
            self.enable_tolerance_rad,
        )
        if not all(math.isfinite(v) and v > 0 for v in values) or not (
            math.isfinite(self.lag_s) and self.lag_s >= 0
        ):
            raise ConfigurationError("drive settings must be finite, lag_s >= 0 and the others > 0")
        if not (isinstance(self.encoder_counts, int) and 16 <= self.encoder_counts <= 2**32):
            raise ConfigurationError(
                f"encoder_counts must be a whole number from 16 to 2**32; "
                f"got {self.encoder_counts!r}"
            )

    @property
    def resolution_rad(self) -> float:
        """One encoder count (rad)."""
        return 2 * math.pi / self.encoder_counts


def joint_index(joint: int | str) -> int:
    """A joint by index (0-19) or name, checked."""
    if isinstance(joint, str):
        if joint not in JOINT_NAMES:
            raise ConfigurationError(
                f"unknown joint {joint!r}; the joints are {', '.join(JOINT_NAMES)}"
            )
        return JOINT_NAMES.index(joint)
    index = int(joint)
    if not 0 <= index < N_JOINTS:
        raise ConfigurationError(f"joint index must be 0 to {N_JOINTS - 1}; got {joint}")
    return index


class DriveController:
    """The 20 drives and their controller, at `q` (rad), at rest, disabled, braked."""

    def __init__(
        self, model: Model, q: np.ndarray, now: float, settings: DriveSettings | None = None
    ) -> None:
        self.settings = settings if settings is not None else DriveSettings()
        self._vmax = np.asarray(model.velocity_limits) * self.settings.speed_factor
        self._amax = np.asarray(model.acceleration_limits) * self.settings.deceleration_factor
        self.q = np.asarray(q, dtype=float).copy()
        """The joints' true angles (rad): the arm itself."""
        self.v = np.zeros(N_JOINTS)
        self._jammed = np.zeros(N_JOINTS, dtype=bool)
        self._jam_for = np.zeros(N_JOINTS)
        self._frozen: dict[int, float] = {}
        self._injected = np.zeros(N_JOINTS, dtype=np.uint16)
        self.restart(now)

    # ------------------------------------------------------------------ its software

    def restart(self, now: float) -> None:
        """The drive controller restarts: counter, clock and sequence from zero, drives
        disabled and braked, faults cleared; the arm stays where it is."""
        self._t0 = self._t = now
        self.counter = 0
        self.seq_echo = 0
        self.gaps = 0
        self._last_seq: int | None = None
        self._last_setpoint_at: float | None = None
        self.q_command = self.q.copy()
        self.enabled = False
        self._enable_flag = False
        self.estop = False
        self.estop_seen_at: float | None = None
        """When the e-stop flag was first seen set (the caller's clock), or None."""
        self.brakes = True
        self.stopped_why = ""
        self.fault = self._injected.copy()
        self.v[:] = 0.0

    def apply(self, setpoint: Setpoint, now: float) -> None:
        """A setpoint arrives at `now`."""
        self.advance(now)
        seq = int(setpoint.seq) % 2**32
        if self._last_seq is not None:
            ahead = seq_diff(self._last_seq, seq)
            if 1 < ahead < 2**31:
                self.gaps += ahead - 1
        self._last_seq = self.seq_echo = seq
        self._last_setpoint_at = now
        if setpoint.estop and not self.estop:
            self.estop_seen_at = now
        self.estop = bool(setpoint.estop)
        rising = setpoint.enable and not self._enable_flag
        self._enable_flag = bool(setpoint.enable)
        q = np.asarray(setpoint.q, dtype=float)
        if not setpoint.enable or self.estop:
            self.enabled = False
        elif rising:
            self._enable(q)
        if self.enabled:
            self.q_command = q.copy()
        self.counter += 1

    def _enable(self, q: np.ndarray) -> None:
        """An enable flag that rises: a stop or a fault is left, unless one persists."""
        self.stopped_why = ""
        self.fault = self._injected.copy()
        far = np.abs(q - self.measured()) > self.settings.enable_tolerance_rad
        if far.any():
            self.fault[far] = FaultCode.ENABLE_FAR
        self.enabled = not self.fault.any()
        if self.enabled:
            self.brakes = False
            self.v[:] = 0.0

    def advance(self, now: float) -> None:
        """Move the arm on to `now`, in steps of at most 5 ms."""
        while self._t < now - 1e-12:
            dt = min(0.005, now - self._t)
            self._step(dt)
            self._t += dt

    def _step(self, dt: float) -> None:
        settings = self.settings
        if (
            self.enabled
            and self._last_setpoint_at is not None
            and self._t + dt - self._last_setpoint_at > settings.watchdog_s + 1e-9
        ):
            self.stopped_why = (
                f"its watchdog: no fresh setpoint for {settings.watchdog_s * 1000:.0f} ms"
            )
            self.enabled = False
        if self.fault.any() and self.enabled:
            self.enabled = False
        if not self.enabled:
            step = np.sign(self.v) * np.minimum(np.abs(self.v), self._amax * dt)
            self.v = self.v - step
            self.v[self._jammed] = 0.0
            self.q = self.q + self.v * dt
            if not np.any(np.abs(self.v) > STANDSTILL_RAD_S):
                self.v[:] = 0.0
                self.brakes = True
            return
        alpha = 1.0 if settings.lag_s == 0 else -math.expm1(-dt / settings.lag_s)
        move = np.clip(alpha * (self.q_command - self.q), -self._vmax * dt, self._vmax * dt)
        move[self._jammed] = 0.0
        self.q = self.q + move
        self.v = move / dt
        behind = self._jammed & (np.abs(self.q_command - self.q) > math.radians(0.5))
        self._jam_for = np.where(behind, self._jam_for + dt, 0.0)
        jam = self._jam_for > settings.jam_s
        if jam.any():
            self.fault[jam] = FaultCode.OVER_TORQUE

    # ------------------------------------------------------------------ what it reports

    def measured(self) -> np.ndarray:
        """The encoders: the true angles to the nearest count (a frozen one stays put)."""
        res = self.settings.resolution_rad
        out = np.round(self.q / res) * res
        for joint, value in self._frozen.items():
            out[joint] = value
        return out

    def feedback(self) -> Feedback:
        """The report as of the last `apply` or `advance`."""
        moving = np.abs(self.v) > STANDSTILL_RAD_S
        status = np.zeros(N_JOINTS, dtype=np.uint16)
        status[:] |= int(Status.ENABLED) if self.enabled else 0
        status[moving] |= int(Status.MOVING)
        status[:] |= int(Status.BRAKE) if self.brakes else 0
        status[self.fault != 0] |= int(Status.FAULT)
        if not self.enabled and moving.any():
            status[:] |= int(Status.STOPPING)
        status[:] |= int(Status.ESTOP) if self.estop else 0
        dq = self.v.copy()
        for joint in self._frozen:
            dq[joint] = 0.0
        return Feedback(
            q=self.measured(),
            dq=dq,
            status=status,
            fault=self.fault.copy(),
            counter=self.counter,
            clock_s=self._t - self._t0,
            seq_echo=self.seq_echo,
            gaps=self.gaps,
            enabled=self.enabled,
            brakes=self.brakes,
            stopped_why=self.stopped_why,
        )

    def tick(self, now: float) -> None:
        """One cycle with no setpoint (the controller's own clock): move on, count."""
        self.advance(now)
        self.counter += 1

    # ------------------------------------------------------------------ faults to inject

    def drive_fault(self, joint: int | str, code: int = int(FaultCode.DRIVE)) -> None:
        """One drive reports a fault (`code`, default `DRIVE`) until `release`."""
        index = joint_index(joint)
        if not 1 <= int(code) <= 0xFFFF:
            raise ConfigurationError(f"a fault code is 1 to 65535; got {code}")
        self._injected[index] = int(code)
        self.fault[index] = int(code)

    def freeze_encoder(self, joint: int | str) -> None:
        """One encoder stops counting at its present reading (the drive does not know)."""
        index = joint_index(joint)
        self._frozen[index] = float(self.measured()[index])

    def jam(self, joint: int | str) -> None:
        """One joint cannot move (it faults `OVER_TORQUE` when driven for `jam_s`)."""
        self._jammed[joint_index(joint)] = True

    def release(self) -> None:
        """Every injected fault taken back (a drive fault clears on the next enable)."""
        self._jammed[:] = False
        self._jam_for[:] = 0.0
        self._frozen.clear()
        self._injected[:] = 0
