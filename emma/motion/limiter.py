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

from emma.arm._kernels import jit
from emma.arm.clearance import pair_clearances, tank_clearances
from emma.arm.model import Model
from emma.arm.spec import INDEPENDENT_JOINT_NAMES, INDEPENDENT_OF_JOINT, N_INDEPENDENT, N_LINKS
from emma.errors import ConfigurationError

_SLACK = 1e-9
"""Relative slack on velocity and acceleration checks (floating point, not physics)."""
TANK_CAP_EXTRA_FT = 1.0
"""The limiter measures the tank's contents up to this far above its slow-down band (ft)."""
_POSITION_SLACK_RAD = 1e-10
"""How far (rad) a stopping point may pass a limit by rounding; the clamp removes it."""
_SEARCH_STEPS = 32
"""Grid points per pass of the brake search (two passes: resolution 1 / 32**2)."""
_CLEARANCE_STEPS = 8
"""Grid points of the clearance brake search (each costs three clearance evaluations)."""


CHECK_WORDS: tuple[str, ...] = (
    "",
    "non-finite command",
    "velocity limit",
    "acceleration limit",
    "at limit",
    "joint limit braking",
    "clearance slow-down",
    "clearance stop",
)
"""What `Limiter.check` codes mean (0: passes unchanged)."""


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
            raise ConfigurationError("clearance slow-down bands and approach speeds must be > 0")
        if not (math.isfinite(self.at_limit_rad) and self.at_limit_rad >= 0):
            raise ConfigurationError("at_limit_rad must be a finite number >= 0")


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


def _limits(values: np.ndarray) -> np.ndarray:
    """A read-only float64 copy (one array type for the kernels, whatever the source)."""
    out = np.array(values, dtype=np.float64)
    out.flags.writeable = False
    return out


@jit
def _candidates_kernel(
    q: np.ndarray,
    dq: np.ndarray,
    V: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    dt: float,
    at_limit: float,
    samples: np.ndarray,
    codes: np.ndarray,
    inside: np.ndarray,
) -> None:
    """For each candidate velocity V[k] `(K, J)` applied this tick from `(q, dq)`: the
    next configuration, the midpoint and the end of its proportional stop (samples
    `(K, 3, J)`), whether both stay inside the limits, and the first joint check it fails
    (codes: 0 none, 1 non-finite, 2 velocity, 3 acceleration, 4 at a limit, 5 position).

    A proportional stop moves `V dt` this tick, then `V (1 - i dt / T) dt` on tick i, until
    rest at T = max_j |V_j| / a_j: `V dt (1 + n - n (n + 1) dt / (2 T))`, n = floor(T / dt).
    """
    K, J = V.shape
    for k in range(K):
        code = 0
        finite = True
        for j in range(J):
            if not math.isfinite(V[k, j]):
                finite = False
        if not finite:
            code = 1
        T = 0.0
        for j in range(J):
            v = V[k, j] if finite else 0.0
            T = max(T, abs(v) / a_max[j])
            if code == 0 and abs(v) > v_max[j] * (1.0 + _SLACK):
                code = 2
        if code == 0:
            for j in range(J):
                if abs(V[k, j] - dq[j]) > a_max[j] * dt * (1.0 + _SLACK):
                    code = 3
        if code == 0:
            for j in range(J):
                v = V[k, j]
                if (q[j] >= upper[j] - at_limit and v > 0) or (
                    q[j] <= lower[j] + at_limit and v < 0
                ):
                    code = 4
        n = math.floor(T / dt)
        ticks = 1.0 + n - n * (n + 1.0) * dt / (2.0 * T) if T > 0 else 1.0
        ok = True
        for j in range(J):
            v = V[k, j] if finite else 0.0
            q_next = q[j] + v * dt
            q_stop = q[j] + v * dt * ticks
            samples[k, 0, j] = q_next
            samples[k, 1, j] = 0.5 * (q_next + q_stop)
            samples[k, 2, j] = q_stop
            low = lower[j] - _POSITION_SLACK_RAD
            high = upper[j] + _POSITION_SLACK_RAD
            if not (low <= q_next <= high and low <= q_stop <= high):
                ok = False
        inside[k] = ok
        if code == 0 and not ok:
            code = 5
        codes[k] = code


def slew_velocity(
    q: np.ndarray, target: np.ndarray, v_max: np.ndarray, a_max: np.ndarray, dt: float
) -> np.ndarray:
    """Velocity `(J,)` along the straight joint-space line from `q` to `target`: the fastest
    that the velocity limits `v_max` allow and from which the acceleration limits `a_max`
    can still stop exactly on the target (`stopping_speed` along the line)."""
    error = np.asarray(target, dtype=float) - q
    distance = float(np.linalg.norm(error))
    if distance == 0.0:
        return np.zeros_like(error)
    u = np.abs(error) / distance
    moving = u > 0
    speed = float(np.min(v_max[moving] / u[moving]))
    accel = float(np.min(a_max[moving] / u[moving]))
    speed = min(speed, float(stopping_speed(distance, accel, dt)))
    return error / distance * speed


def reach_ft_per_rad(model: Model) -> np.ndarray:
    """For each independent joint `(11,)`: how far (ft) a point of the arm can move per rad
    of it, at most: the length of the chain after each joint it drives, summed."""
    lengths = np.asarray(model.arm.link_lengths_ft)
    # The first link each of the 20 joints moves; the jaws move no capsule.
    first_link = (0, 1, 2, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, N_LINKS, N_LINKS)
    after = np.array([lengths[k:].sum() for k in first_link])
    return after @ model.coupling_matrix


class Limiter:
    """Joint position, velocity and acceleration limits, braking and clearance, per tick.

    model: the robot (limits of the 11 independent joints, collision model).
    dt: the tick (s).
    """

    def __init__(self, model: Model, dt: float, settings: LimiterSettings | None = None) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"dt must be a positive number of seconds; got {dt}")
        self.model = model
        self.dt = float(dt)
        self.settings = settings if settings is not None else LimiterSettings()
        # Read-only copies of the model's limits, always: a model's arrays are read-only
        # when computed here and writable when a pickled model brought them (a new world
        # sent to the controller process), and each mix is another signature of
        # `_candidates_kernel`, compiled on the spot with the GIL held: a tick-long stall.
        self.lower = _limits(model.independent_lower)
        self.upper = _limits(model.independent_upper)
        self.velocity_limits = _limits(model.independent_velocity_limits)
        self.acceleration_limits = _limits(model.independent_acceleration_limits)
        s = self.settings
        self._band = np.array([s.tank_slowdown_ft, s.self_slowdown_ft])
        self._approach = np.array([s.tank_approach_ft_s, s.self_approach_ft_s])
        self._legal = np.array([model.arm.tank_clearance_ft, model.arm.self_clearance_ft])
        # Clearances far above the slow-down band change nothing here: measure the tank's
        # contents no farther (min(clearance, cap), never more than the truth).
        self._tank_cap_ft = (
            math.inf
            if model.tank.is_empty
            else model.arm.tank_clearance_ft + s.tank_slowdown_ft + TANK_CAP_EXTRA_FT
        )
        self._expand = list(INDEPENDENT_OF_JOINT)
        self._reach = reach_ft_per_rad(model)

    # ------------------------------------------------------------------ pure pieces

    def margins(self, q11: np.ndarray) -> np.ndarray:
        """Tank and self clearance above the legal minimum `(..., 2)` ft of `q11` `(..., 11)`."""
        q11 = np.asarray(q11, dtype=float)
        points = self.model.chain_points(q11[..., self._expand])
        tank = tank_clearances(self.model, points, self._tank_cap_ft)
        pairs = pair_clearances(self.model, points).min(axis=-1)
        return np.stack([tank, pairs], axis=-1) - self._legal

    def _near_margins(
        self,
        samples: np.ndarray,
        q11: np.ndarray,
        margins_now: np.ndarray,
        exact_below: np.ndarray | None = None,
    ) -> np.ndarray:
        """`margins` of configurations `(..., 11)` near `q11`, whose margins are known.

        Self margins are exact (a compiled loop). A tank margin is exact where it could
        matter, else the lower bound `margins_now - B`: no point of the arm moves further
        than B = sum_k reach_k |dq_k| (ft), so the tank clearance cannot fall by more. It
        matters where the bound is below `exact_below` `(...)` (default: the top of the
        slow-down band).
        """
        samples = np.asarray(samples, dtype=float)
        lower = margins_now[0] - np.abs(samples - q11) @ self._reach
        points = self.model.chain_points(samples[..., self._expand])
        out = np.empty((*samples.shape[:-1], 2))
        out[..., 1] = pair_clearances(self.model, points).min(axis=-1) - self._legal[1]
        out[..., 0] = lower
        near = lower < (self._band[0] if exact_below is None else exact_below)
        if near.any():
            tank = tank_clearances(self.model, points[near], self._tank_cap_ft)
            out[near, 0] = tank - self._legal[0]
        return out

    def _stop_margins(
        self, samples: np.ndarray, q11: np.ndarray, margins_now: np.ndarray
    ) -> np.ndarray:
        """Margins `(K, 3, 2)` of stop samples `(K, 3, 11)`, exact where a check needs them:
        the next configuration for the slow-down, the stopping motion for the legal floor."""
        allowed = self._allowed_drop(margins_now)[0]
        floor = min(float(margins_now[0]), 0.0)
        exact_below = np.full(samples.shape[:-1], floor)
        exact_below[:, 0] = max(floor, float(margins_now[0]) - allowed)
        return self._near_margins(samples, q11, margins_now, exact_below)

    def stop_time(self, dq11: np.ndarray) -> np.ndarray:
        """Time `(...)` s of a proportional stop at the acceleration limits from `dq11`."""
        return np.max(np.abs(dq11) / self.acceleration_limits, axis=-1)

    def brake(self, dq11: np.ndarray) -> np.ndarray:
        """The velocity one tick of a proportional stop leaves (same direction, or zero)."""
        T = self.stop_time(dq11)
        factor = np.where(np.greater(T, self.dt), 1.0 - self.dt / np.where(T > 0, T, 1.0), 0.0)
        return dq11 * factor[..., None]

    def _candidates(
        self, q11: np.ndarray, dq11: np.ndarray, candidates: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint checks of candidate velocities `(K, 11)` (see `_candidates_kernel`):
        samples `(K, 3, 11)` (next, midway, stop point), codes `(K,)`, inside `(K,)`."""
        V = np.ascontiguousarray(candidates, dtype=float).reshape(-1, N_INDEPENDENT)
        samples = np.empty((V.shape[0], 3, N_INDEPENDENT))
        codes = np.empty(V.shape[0], dtype=np.int64)
        inside = np.empty(V.shape[0], dtype=np.bool_)
        _candidates_kernel(
            np.ascontiguousarray(q11, dtype=float),
            np.ascontiguousarray(dq11, dtype=float),
            V,
            self.lower,
            self.upper,
            self.velocity_limits,
            self.acceleration_limits,
            self.dt,
            self.settings.at_limit_rad,
            samples,
            codes,
            inside,
        )
        return samples, codes, inside

    def stop_point(self, q11: np.ndarray, dq11: np.ndarray) -> np.ndarray:
        """Where a proportional stop ends when `dq11` `(..., 11)` is applied this tick from
        `q11` `(11,)`: `dq dt` this tick, then `dq (1 - k dt / T) dt` on tick k, until rest."""
        dq11 = np.asarray(dq11, dtype=float)
        return self._candidates(q11, np.zeros(N_INDEPENDENT), dq11)[0][:, 2].reshape(dq11.shape)

    def within_limits(self, q11: np.ndarray, dq11: np.ndarray) -> np.ndarray:
        """Per candidate velocity `(K, 11)`: this tick and its stop stay inside the limits."""
        return self._candidates(q11, np.zeros(N_INDEPENDENT), dq11)[2]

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

    # ------------------------------------------------------------------ checks for planners

    def check(
        self, q11: np.ndarray, dq11: np.ndarray, candidates: np.ndarray, margins_now: np.ndarray
    ) -> np.ndarray:
        """The first limit each candidate velocity `(K, 11)` would meet `(K,)` int: 0 when
        `apply` would pass it unchanged, else an index into `CHECK_WORDS`.

        Planners (the robotic mode's path follower) pick among passing candidates, so that
        the limiter does not bend their motion off the path. margins_now: `margins(q11)`.
        """
        samples, codes, _ = self._candidates(q11, dq11, candidates)
        free = codes == 0
        if free.any():
            around = self._stop_margins(samples[free], q11, margins_now)
            drop = margins_now - around[:, 0, :]
            slowed = np.any(drop > self._allowed_drop(margins_now) + _SLACK, axis=-1)
            stopped = ~self._clearance_ok(margins_now, around)
            codes[free] = np.where(slowed, 6, np.where(stopped, 7, 0))
        return codes

    def admissible(
        self, q11: np.ndarray, dq11: np.ndarray, candidates: np.ndarray, margins_now: np.ndarray
    ) -> np.ndarray:
        """Which candidate velocities `(K, 11)` `apply` would pass unchanged `(K,)` bool."""
        return self.check(q11, dq11, candidates, margins_now) == 0

    # ------------------------------------------------------------------ one tick

    def apply(
        self,
        q11: np.ndarray,
        dq11: np.ndarray,
        request: np.ndarray,
        *,
        margins_now: np.ndarray | None = None,
    ) -> Limited:
        """One tick from the commanded state `(q11, dq11)` with the mode's `request` (rad/s).

        margins_now: `margins(q11)` when the caller has it (the previous tick's
        `Limited.margins_ft`), else computed. Returns the new commanded state inside every
        limit, the words for what bound it and the margins of the new state.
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

        if margins_now is None:
            margins_now = self.margins(q11)
        allowed = self._allowed_drop(margins_now)
        slowed = np.zeros(2, dtype=bool)
        if np.isfinite(allowed).any() and v.any():
            # Inside a slow-down band: how much would this step cost in clearance?
            drop = margins_now - self._near_margins(q11 + v * dt, q11, margins_now)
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

        samples = self._stop_margins(self._candidates(q11, dq11, v)[0], q11, margins_now)
        if not self._clearance_ok(margins_now, samples)[0]:
            bad = samples[0].min(axis=0) < np.minimum(margins_now, 0.0) - _SLACK
            kinds = [k for k, b in zip(("tank", "self"), bad, strict=True) if b]
            lambdas = np.linspace(0.0, 1.0, _CLEARANCE_STEPS + 1)[:-1]
            V = v_brake + lambdas[:, None] * (v - v_brake)
            around = self._stop_margins(self._candidates(q11, dq11, V)[0], q11, margins_now)
            ok = self._clearance_ok(margins_now, around)
            ok &= self.within_limits(q11, V)
            ok[0] = True  # braking is the best there is, even if it cannot keep clearance
            v = V[int(np.flatnonzero(ok)[-1])]
            samples = self._stop_margins(self._candidates(q11, dq11, v)[0], q11, margins_now)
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
