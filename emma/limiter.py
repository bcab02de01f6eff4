"""The one limiter: the last stage of every mode, applied on every tick.

It works on the 11 independent joints (radians, rad/s) and the controller expands its
output to the 20 angles, so the stage coupling holds by construction. Given the commanded
state `(q, dq)` and the velocity a mode asks for, one tick of `dt` seconds:

1. rejects a non-finite request (the request becomes "stop");
2. at a position limit, drops the request's component that points out of the limits;
3. scales the request into the velocity limits (one factor for all joints);
4. slows motion that reduces tank or self clearance inside a slow-down band above the legal
   minimum (the paper's force/position feedback constraint), down to zero at the minimum;
5. limits the change of velocity to the acceleration limits (one factor for all joints);
6. brakes all joints, keeping the direction, when the stopping point would pass a limit;
7. brakes when the clearance along the stopping motion would fall below the legal minimum;
8. integrates `q += dq * dt` and clamps into the limits.

Stopping is always "proportional": every joint slows by the same factor per tick, so the
direction of motion in joint space is kept and all joints come to rest together, in
`T = max_j |dq_j| / a_j` seconds. `stop_point` gives where such a stop ends, exactly for
the discrete ticks; braking never moves that point, so a motion that could stop inside
the limits (and with clearance) when it was chosen still can on every later tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from emma.clearance import link_tank_clearances, pair_clearances
from emma.model import INDEPENDENT_JOINT_NAMES, INDEPENDENT_OF_JOINT, N_INDEPENDENT, Model

_SLACK = 1e-9
"""Relative slack on velocity and acceleration checks (floating point, not physics)."""
_POSITION_SLACK_RAD = 1e-10
"""How far (rad) a stopping point may pass a limit by rounding; the clamp removes it."""
_SEARCH_STEPS = 32
"""Grid points per pass of the brake search (two passes: resolution 1 / 32**2)."""
_CLEARANCE_STEPS = 8
"""Grid points of the clearance brake search (each costs three clearance evaluations)."""


@dataclass(frozen=True)
class LimiterSettings:
    """Clearance constraint and tolerances of the limiter.

    tank_slowdown_ft, self_slowdown_ft: width of the band above the legal clearance (0.25 ft
      from the tank, 0.1 ft between links) inside which approach is slowed down.
    tank_approach_ft_s, self_approach_ft_s: the fastest approach allowed at the top of the
      band; it falls linearly to zero at the legal clearance.
    at_limit_rad: a joint this close to a position limit counts as at it.
    """

    tank_slowdown_ft: float = 2.0
    self_slowdown_ft: float = 0.25
    tank_approach_ft_s: float = 1.0
    self_approach_ft_s: float = 0.25
    at_limit_rad: float = 1e-9

    def __post_init__(self) -> None:
        values = (
            self.tank_slowdown_ft,
            self.self_slowdown_ft,
            self.tank_approach_ft_s,
            self.self_approach_ft_s,
        )
        if not all(math.isfinite(v) and v > 0 for v in values):
            raise ValueError("clearance slow-down bands and approach speeds must be > 0")
        if not (math.isfinite(self.at_limit_rad) and self.at_limit_rad >= 0):
            raise ValueError("at_limit_rad must be a finite number >= 0")


class Limited(NamedTuple):
    """One limited tick: the new commanded state and what bound it.

    q11 (11,) rad, dq11 (11,) rad/s; limits: words for every limit that changed the request;
    margins_ft (2,): tank and self clearance of the new q above the legal minimum.
    """

    q11: np.ndarray
    dq11: np.ndarray
    limits: tuple[str, ...]
    margins_ft: np.ndarray


def stopping_speed(
    distance: np.ndarray | float, acceleration: np.ndarray | float, dt: float
) -> np.ndarray:
    """Largest speed that moves one tick and then, slowing by `acceleration * dt` per tick,
    comes to rest within `distance` (exact for the discrete ticks; 0 for distance <= 0).

    Moving `v` for a tick, then `v - a dt`, `v - 2 a dt`, ... travels exactly `distance`
    at this speed, so following it tick by tick lands on the end point with zero speed.
    """
    distance = np.maximum(np.asarray(distance, dtype=float), 0.0)
    acceleration = np.asarray(acceleration, dtype=float)
    unit = acceleration * dt * dt
    d = distance / unit
    n = np.floor((np.sqrt(8.0 * d + 1.0) - 1.0) / 2.0)
    return acceleration * dt * (d / (n + 1.0) + n / 2.0)


class Limiter:
    """Joint position, velocity and acceleration limits, braking and clearance, per tick.

    model: the robot (limits of the 11 independent joints, collision model).
    dt: the tick (s).
    """

    def __init__(self, model: Model, dt: float, settings: LimiterSettings | None = None) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds; got {dt}")
        self.model = model
        self.dt = float(dt)
        self.settings = settings if settings is not None else LimiterSettings()
        self.lower = np.asarray(model.independent_lower)
        self.upper = np.asarray(model.independent_upper)
        self.velocity_limits = np.asarray(model.independent_velocity_limits)
        self.acceleration_limits = np.asarray(model.independent_acceleration_limits)
        s = self.settings
        self._band = np.array([s.tank_slowdown_ft, s.self_slowdown_ft])
        self._approach = np.array([s.tank_approach_ft_s, s.self_approach_ft_s])
        self._legal = np.array([model.arm.tank_clearance_ft, model.arm.self_clearance_ft])
        self._expand = list(INDEPENDENT_OF_JOINT)

    # ------------------------------------------------------------------ pure pieces

    def margins(self, q11: np.ndarray) -> np.ndarray:
        """Tank and self clearance above the legal minimum `(..., 2)` ft of `q11` `(..., 11)`."""
        q11 = np.asarray(q11, dtype=float)
        points = self.model.chain_points(q11[..., self._expand])
        tank = link_tank_clearances(self.model, points)[0].min(axis=-1)
        pairs = pair_clearances(self.model, points).min(axis=-1)
        return np.stack([tank, pairs], axis=-1) - self._legal

    def stop_time(self, dq11: np.ndarray) -> np.ndarray:
        """Time `(...)` s of a proportional stop at the acceleration limits from `dq11`."""
        return np.max(np.abs(dq11) / self.acceleration_limits, axis=-1)

    def brake(self, dq11: np.ndarray) -> np.ndarray:
        """The velocity one tick of a proportional stop leaves (same direction, or zero)."""
        T = self.stop_time(dq11)
        factor = np.where(np.greater(T, self.dt), 1.0 - self.dt / np.where(T > 0, T, 1.0), 0.0)
        return dq11 * factor[..., None]

    def stop_point(self, q11: np.ndarray, dq11: np.ndarray) -> np.ndarray:
        """Where a proportional stop ends when `dq11` is applied this tick from `q11`.

        The arm moves `dq * dt` this tick, then `dq (1 - k dt / T) dt` on tick k, until rest.
        """
        dt = self.dt
        T = self.stop_time(dq11)
        n = np.floor(T / dt)
        safe_T = np.where(T > 0, T, 1.0)
        ticks = np.where(T > 0, 1.0 + n - n * (n + 1.0) * dt / (2.0 * safe_T), 1.0)
        return q11 + dq11 * (dt * ticks)[..., None]

    def within_limits(self, q11: np.ndarray, dq11: np.ndarray) -> np.ndarray:
        """Per candidate velocity `(K, 11)`: this tick and its stop stay inside the limits."""
        slack = _POSITION_SLACK_RAD
        ok = np.ones(dq11.shape[:-1], dtype=bool)
        for point in (q11 + dq11 * self.dt, self.stop_point(q11, dq11)):
            inside = (point >= self.lower - slack) & (point <= self.upper + slack)
            ok &= np.all(inside, axis=-1)
        return ok

    def _blocked(self, q11: np.ndarray, dq11: np.ndarray) -> np.ndarray:
        """Joints at a limit asked to move out of it `(..., 11)`."""
        eps = self.settings.at_limit_rad
        return ((q11 >= self.upper - eps) & (dq11 > 0)) | ((q11 <= self.lower + eps) & (dq11 < 0))

    def _allowed_drop(self, margins_now: np.ndarray) -> np.ndarray:
        """Largest clearance loss `(2,)` ft allowed this tick: the approach slows linearly
        to zero at the legal minimum; outside the band it is not limited."""
        fraction = np.clip(margins_now / self._band, 0.0, 1.0)
        drop = self.dt * self._approach * fraction
        return np.where(margins_now < self._band, drop, np.inf)

    def _clearance_ok(self, margins_now: np.ndarray, margins_path: np.ndarray) -> np.ndarray:
        """Margins `(K, P, 2)` along stopping motions never below the legal minimum (or below
        the present margin, when the arm is already inside it)."""
        floor = np.minimum(margins_now, 0.0) - _SLACK
        return np.all(margins_path >= floor, axis=(-1, -2))

    def _stop_samples(self, q11: np.ndarray, dq11: np.ndarray) -> np.ndarray:
        """Configurations `(K, 3, 11)` checked for clearance: next tick, midway, stop point."""
        q_next = q11 + dq11 * self.dt
        q_stop = self.stop_point(q11, dq11)
        return np.stack([q_next, 0.5 * (q_next + q_stop), q_stop], axis=-2)

    # ------------------------------------------------------------------ checks for planners

    def admissible(
        self, q11: np.ndarray, dq11: np.ndarray, candidates: np.ndarray, margins_now: np.ndarray
    ) -> np.ndarray:
        """Which candidate velocities `(K, 11)` `apply` would pass unchanged `(K,)` bool.

        Planners (the robotic mode's path follower) pick among these, so that the limiter
        does not bend their motion off the path. margins_now: `margins(q11)` `(2,)`.
        """
        V = np.asarray(candidates, dtype=float)
        ok = np.all(np.isfinite(V), axis=-1)
        V = np.where(np.isfinite(V), V, 0.0)
        ok &= np.all(np.abs(V) <= self.velocity_limits * (1 + _SLACK), axis=-1)
        ok &= np.all(np.abs(V - dq11) <= self.acceleration_limits * self.dt * (1 + _SLACK), axis=-1)
        ok &= ~np.any(self._blocked(q11, V), axis=-1)
        ok &= self.within_limits(q11, V)
        samples = self.margins(self._stop_samples(q11, V))
        drop = margins_now - samples[:, 0, :]
        ok &= np.all(drop <= self._allowed_drop(margins_now) + _SLACK, axis=-1)
        ok &= self._clearance_ok(margins_now, samples)
        return ok

    # ------------------------------------------------------------------ one tick

    def apply(self, q11: np.ndarray, dq11: np.ndarray, request: np.ndarray) -> Limited:
        """One tick from the commanded state `(q11, dq11)` with the mode's `request` (rad/s).

        Returns the new commanded state inside every limit and the words for what bound it.
        """
        dt = self.dt
        limits: list[str] = []
        v = np.array(request, dtype=float).reshape(N_INDEPENDENT)
        if not np.all(np.isfinite(v)):
            limits.append("non-finite command rejected")
            v = np.zeros(N_INDEPENDENT)

        blocked = self._blocked(q11, v)
        if blocked.any():
            v[blocked] = 0.0
            names = ", ".join(INDEPENDENT_JOINT_NAMES[j] for j in np.flatnonzero(blocked))
            limits.append(f"at limit: {names}")

        ratio = float(np.max(np.abs(v) / self.velocity_limits))
        if ratio > 1.0:
            v /= ratio
            limits.append("velocity limit")

        both = self.margins(np.stack([q11, q11 + v * dt]))
        margins_now = both[0]
        drop = margins_now - both[1]
        allowed = self._allowed_drop(margins_now)
        slowed = drop > allowed
        if slowed.any():
            factor = float(np.min(np.where(slowed, allowed / np.where(slowed, drop, 1.0), 1.0)))
            v *= max(factor, 0.0)
            kinds = [k for k, s in zip(("tank", "self"), slowed, strict=True) if s]
            limits.append(f"clearance slow-down: {', '.join(kinds)}")

        change = v - dq11
        ratio = float(np.max(np.abs(change) / (self.acceleration_limits * dt)))
        if ratio > 1.0:
            v = dq11 + change / ratio
            limits.append("acceleration limit")

        v_brake = self.brake(dq11)
        if not self.within_limits(q11, v[None])[0]:
            stop = self.stop_point(q11, v)
            over = (stop > self.upper + _POSITION_SLACK_RAD) | (
                stop < self.lower - _POSITION_SLACK_RAD
            )
            v = self._search(v_brake, v, lambda V: self.within_limits(q11, V))
            names = ", ".join(INDEPENDENT_JOINT_NAMES[j] for j in np.flatnonzero(over))
            limits.append(f"braking for joint limit: {names or 'limits'}")

        samples = self.margins(self._stop_samples(q11, v[None]))
        if not self._clearance_ok(margins_now, samples)[0]:
            bad = samples[0].min(axis=0) < np.minimum(margins_now, 0.0) - _SLACK
            kinds = [k for k, b in zip(("tank", "self"), bad, strict=True) if b]
            lambdas = np.linspace(0.0, 1.0, _CLEARANCE_STEPS + 1)[:-1]
            V = v_brake + lambdas[:, None] * (v - v_brake)
            ok = self._clearance_ok(margins_now, self.margins(self._stop_samples(q11, V)))
            ok &= self.within_limits(q11, V)
            ok[0] = True  # braking is the best there is, even if it cannot keep clearance
            v = V[int(np.flatnonzero(ok)[-1])]
            samples = self.margins(self._stop_samples(q11, v[None]))
            limits.append(f"clearance stop: {', '.join(kinds)}")

        q_new = np.clip(q11 + v * dt, self.lower, self.upper)
        dq_new = (q_new - q11) / dt
        return Limited(q_new, dq_new, tuple(limits), samples[0, 0])

    @staticmethod
    def _search(
        v0: np.ndarray, v1: np.ndarray, feasible: Callable[[np.ndarray], np.ndarray]
    ) -> np.ndarray:
        """The feasible velocity nearest `v1` on the segment from `v0` (feasible) to `v1`."""
        lo, hi = 0.0, 1.0
        for _ in range(2):
            lambdas = np.linspace(lo, hi, _SEARCH_STEPS + 1)
            ok = feasible(v0 + lambdas[:, None] * (v1 - v0))
            ok[0] = True  # v0, or the feasible end of the previous pass
            i = int(np.flatnonzero(ok)[-1])
            if i == len(lambdas) - 1:
                lo = hi = lambdas[i]
                break
            lo, hi = lambdas[i], lambdas[i + 1]
        return v0 + lo * (v1 - v0)
