"""Robotic mode's path follower: online time scaling of a planned path under the limiter.

The follower owns the progress `s` (ft of TCP path) and its rate `sdot` (ft/s). Each tick it
proposes a few next progress values, from the fastest it wants (TCP speed limit times the
speed scale, its acceleration, a speed profile that slows down in time for curves and the
end) down to braking, turns each into the joint velocity that lands on `path.q_at(s)`, and
keeps the fastest one the limiter would pass unchanged (`Limiter.admissible`). So a joint
limit slows the progress along the path and the TCP stays on it. When nothing is
admissible (a sharp re-plan while moving) it asks for the slowest candidate and the limiter
decides; the arm rejoins the path as the progress slows.

The profile is computed once per path: at samples of the path, the speed the joint
velocity and acceleration limits allow (`|dq/ds| sdot <= v`, `|d2q/ds2| sdot^2 <= a`), then
lowered so that it can always slow down at a conservative path deceleration to the next
samples and to rest at the end.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from emma.kinematics import tcp_and_jacobian
from emma.limiter import Limiter, stopping_speed
from emma.model import (
    FIRST_JOINT_OF_INDEPENDENT,
    INDEPENDENT_OF_JOINT,
    N_INDEPENDENT,
    N_POSITIONING,
)

if TYPE_CHECKING:
    from emma.ik import TableIK

_SAMPLE_FT = 0.05
"""Spacing of the profile's samples along the path (ft)."""
_MAX_SAMPLES = 4000
_CANDIDATES = 12
"""Progress values tried per tick (one batched admissibility check)."""
_PROFILE_MARGIN = 0.9
"""Fraction of the limit-derived speed the profile uses (the rest absorbs curvature error)."""
_POSITIONING = list(FIRST_JOINT_OF_INDEPENDENT[:N_POSITIONING])


class PathFollower:
    """Follows one planned path (`emma.paths.Path`) from the state it was planned at.

    path: anything with `length_ft`, `q_at(s)` (..., 20), `point_at(s)` (..., 3) and
    `waypoints_ft` (M, 3). limiter: the controller's limiter (limits, tick).
    sdot_ft_s: the TCP speed along the path at the start (continuity of a re-plan).
    """

    def __init__(
        self,
        path: Any,
        limiter: Limiter,
        *,
        tcp_speed_ft_s: float,
        tcp_acceleration_ft_s2: float,
        sdot_ft_s: float = 0.0,
        ik_error_ft: float | None = None,
    ) -> None:
        self.path = path
        self.limiter = limiter
        self.length_ft = float(path.length_ft)
        self.tcp_speed_ft_s = float(tcp_speed_ft_s)
        self.tcp_acceleration_ft_s2 = float(tcp_acceleration_ft_s2)
        self.ik_error_ft = ik_error_ft
        preview = np.array(path.waypoints_ft, dtype=float)
        preview.flags.writeable = False
        self.preview_ft = preview
        self.progress_ft = 0.0
        self.sdot_ft_s = max(0.0, float(sdot_ft_s))
        self._pending: tuple[float, float] | None = None
        self._build_profile()

    @classmethod
    def plan(
        cls,
        ik: TableIK,
        limiter: Limiter,
        *,
        q11: np.ndarray,
        dq11: np.ndarray,
        target_ft: np.ndarray,
        tcp_speed_ft_s: float,
        tcp_acceleration_ft_s2: float,
        ik_error_ft: float | None = None,
    ) -> PathFollower:
        """Plan a path from the commanded state `(q11, dq11)` to `target_ft` and follow it,
        starting at the TCP speed the arm has along the new path."""
        from emma.paths import plan_path

        q20 = np.asarray(q11)[list(INDEPENDENT_OF_JOINT)]
        path = plan_path(ik, q20, np.asarray(target_ft, dtype=float))
        follower = cls(
            path,
            limiter,
            tcp_speed_ft_s=tcp_speed_ft_s,
            tcp_acceleration_ft_s2=tcp_acceleration_ft_s2,
            ik_error_ft=ik_error_ft,
        )
        if np.any(dq11) and follower.length_ft > 0:
            _, jacobian = tcp_and_jacobian(ik.model.arm, q20)
            v_tcp = jacobian @ np.asarray(dq11)[:N_POSITIONING]
            ahead = min(follower.length_ft, 1e-3)
            tangent = np.asarray(path.point_at(ahead)) - np.asarray(path.point_at(0.0))
            norm = float(np.linalg.norm(tangent))
            if norm > 0:
                follower.sdot_ft_s = max(0.0, float(v_tcp @ tangent) / norm)
        return follower

    # ------------------------------------------------------------------ profile

    def _build_profile(self) -> None:
        L = self.length_ft
        n = int(min(_MAX_SAMPLES, max(3, math.ceil(L / _SAMPLE_FT) + 1)))
        s = np.linspace(0.0, L, n)
        q10 = np.asarray(self.path.q_at(s))[:, _POSITIONING]
        limiter = self.limiter
        v_max = limiter.velocity_limits[:N_POSITIONING]
        a_max = limiter.acceleration_limits[:N_POSITIONING]
        if L > 0:
            d1 = np.gradient(q10, s, axis=0)
            d2 = np.gradient(d1, s, axis=0)
        else:
            d1 = d2 = np.zeros_like(q10)
        with np.errstate(divide="ignore"):
            by_velocity = np.min(v_max / np.abs(d1), axis=1)
            by_curvature = np.min(np.sqrt(a_max / np.abs(d2)), axis=1)
            # How hard the arm can slow along the path (ft/s²), with room for curvature.
            brake = np.min(a_max / np.abs(d1), axis=1)
        mvc = _PROFILE_MARGIN * np.minimum(by_velocity, by_curvature)
        mvc = np.minimum(mvc, 1e6)
        self._a_path = float(min(self.tcp_acceleration_ft_s2, 0.5 * np.min(np.minimum(brake, 1e6))))
        self._a_brake = np.minimum(brake, 1e6)
        mvc[-1] = 0.0
        # v(s) <= min over s' >= s of sqrt(mvc(s')^2 + 2 a (s' - s)): a reverse running minimum.
        energy = mvc**2 + 2.0 * self._a_path * s
        suffix = np.minimum.accumulate(energy[::-1])[::-1]
        self._profile = np.sqrt(np.maximum(suffix - 2.0 * self._a_path * s, 0.0))
        self._s = s

    # ------------------------------------------------------------------ per tick

    @property
    def arrived(self) -> bool:
        """At the end of the path and at rest along it."""
        return self.progress_ft >= self.length_ft and self.sdot_ft_s == 0.0

    def request(
        self, q11: np.ndarray, dq11: np.ndarray, speed_scale: float, margins_now: np.ndarray
    ) -> tuple[np.ndarray, tuple[str, ...]]:
        """The joint velocity (11,) rad/s for this tick, and notes on what slowed it."""
        limiter = self.limiter
        dt = limiter.dt
        L = self.length_ft
        s, sdot = self.progress_ft, self.sdot_ft_s
        profile = float(np.interp(s, self._s, self._profile))
        end = float(stopping_speed(L - s, self._a_path, dt))
        desired = min(
            self.tcp_speed_ft_s * speed_scale, sdot + self.tcp_acceleration_ft_s2 * dt, profile, end
        )
        desired = max(desired, 0.0)
        brake = float(np.interp(s, self._s, self._a_brake))
        lowest = max(0.0, sdot - brake * dt)
        speeds = np.linspace(desired, min(desired, lowest), _CANDIDATES)
        s_next = np.minimum(s + speeds * dt, L)
        q10 = np.asarray(self.path.q_at(s_next))[:, _POSITIONING]
        V = np.empty((len(speeds), N_INDEPENDENT))
        V[:, :N_POSITIONING] = (q10 - q11[:N_POSITIONING]) / dt
        gripper = float(dq11[-1])
        step = float(limiter.acceleration_limits[-1]) * dt
        V[:, -1] = math.copysign(max(abs(gripper) - step, 0.0), gripper)
        ok = limiter.admissible(q11, dq11, V, margins_now)
        notes: tuple[str, ...] = ()
        if ok.any():
            i = int(np.argmax(ok))
            if i > 0:
                notes = ("path slowed by joint or clearance limits",)
        else:
            i = len(speeds) - 1
            notes = ("path follower: limits hold the arm off the path",)
        self._pending = (float(s_next[i]), float(s_next[i] - s) / dt)
        return V[i], notes

    def advance(self, q11: np.ndarray) -> None:
        """Commit the progress of the tick whose request the limiter has applied."""
        if self._pending is not None:
            self.progress_ft, self.sdot_ft_s = self._pending
            self._pending = None
