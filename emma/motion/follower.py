"""Robotic mode's path follower: online time scaling of a planned path under the limiter.

The follower owns the progress `s` (ft of TCP path) and its rate `sdot` (ft/s). Each tick it
proposes a few next progress values, from the fastest it wants (TCP speed limit times the
speed scale, its acceleration, a speed profile that slows down in time for corners and the
end) down to braking, turns each into the joint velocity that lands on `path.q_at(s)`, and
keeps the fastest one that the limiter would pass unchanged (`Limiter.check`) and that keeps
the TCP within its speed limit. So a joint limit slows the progress along the path and the
TCP stays on it. When nothing passes (a re-plan the joints cannot turn into at once, or a
jump of the table IK between arm shapes) it slews in joint space, within the limits, to
the nearest point ahead on the path and goes on from there; it never stands still short
of the end (a creep speed), and gives the path up when the limits hold the arm for 5 s.

The profile looks ahead: the path is sampled one full-speed tick apart, a little further
than the arm needs to stop, and extended as it moves (the samples ride along with the
candidates' IK query). Table IK is continuous but its slope jumps at cell edges, so the
profile bounds the speed by the velocity limits (`|dq/ds| sdot <= v`) and by the change of
slope met within one tick (`|delta dq/ds| sdot <= a dt`), then lowers it so that the arm
can always slow down in time at a conservative path deceleration, to rest at the end.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from emma.arm._kernels import jit
from emma.arm.kinematics import tcp_and_jacobian
from emma.arm.spec import (
    FIRST_JOINT_OF_INDEPENDENT,
    INDEPENDENT_OF_JOINT,
    N_INDEPENDENT,
    N_POSITIONING,
)
from emma.motion import paths
from emma.motion.limiter import CHECK_WORDS, Limiter, slew_velocity, stopping_speed

if TYPE_CHECKING:
    from emma.ik.table_ik import TableIK

_MAX_SPACING_FT = 0.015
"""Largest spacing of the profile's samples (ft): one 50 Hz tick at 0.75 ft/s."""
_LOOK_MARGIN_FT = 0.5
"""How much further than the stopping distance the samples reach ahead (ft)."""
_MAX_NEW_SAMPLES = 16
"""Samples added per tick at most (the look-ahead catches up over a few ticks)."""
_CANDIDATES = 12
"""Progress values tried per tick (one batched IK query and limiter check)."""
_CREEP_FT_S = 0.01
"""Slowest progress the follower asks for short of the end of the path (ft/s)."""
_STALL_S = 5.0
"""No progress for this long short of the end: the follower gives the path up."""
_PROFILE_MARGIN = 0.9
"""Fraction of the limit-derived speed the profile uses."""
_POSITIONING = list(FIRST_JOINT_OF_INDEPENDENT[:N_POSITIONING])
_EXPAND = list(INDEPENDENT_OF_JOINT)


@jit
def window_profile(
    s: np.ndarray,
    q: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    dt: float,
    margin: float,
    stop_at_end: bool,
    blocked: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The speed profile over samples `s` `(n,)` ft (n >= 3) of a path `q` `(n, J)` rad.

    Returns sdot² `(n,)`: the largest at each sample from which the arm can slow down in
    time for every later sample's bound (zero where `blocked` `(n,)`, and at the last when
    `stop_at_end`), with
    every joint within `margin` of its limits; and dq/ds, d²q/ds² `(n, J)`.

    Bounds per sample: velocity |q'| sdot <= v; a change of slope met within one tick,
    |delta q'| sdot <= a dt (table IK's slope jumps at cell edges; over two intervals, so a
    corner between samples is seen whole); and some path acceleration sddot keeping every
    |q' sddot + q'' sdot²| <= a: joint j allows sddot in [-a_j/|q'_j| + b_j x, a_j/|q'_j| +
    b_j x] with b = -q''/q', x = sdot², so two joints' ranges meet while
    (b_j - b_i) x <= a_i/|q'_i| + a_j/|q'_j|. The backward pass x_k = x_{k+1} - 2 h sddot
    with the least sddot, linear in x, has a closed form at every step.
    """
    n, joints = q.shape
    slope = np.empty((n - 1, joints))
    h = np.empty(n - 1)
    for i in range(n - 1):
        h[i] = s[i + 1] - s[i]
        for j in range(joints):
            slope[i, j] = (q[i + 1, j] - q[i, j]) / h[i]
    tangent = np.empty((n, joints))
    curvature = np.zeros((n, joints))
    x_max = np.empty(n)
    width = np.empty(joints)
    b = np.empty(joints)
    for i in range(n):
        before = slope[max(i - 1, 0)]
        after = slope[min(i, n - 2)]
        best = 1e12
        for j in range(joints):
            tangent[i, j] = 0.5 * (before[j] + after[j])
            if 0 < i < n - 1:
                curvature[i, j] = (after[j] - before[j]) / (0.5 * (h[i - 1] + h[i]))
            peak = max(abs(before[j]), abs(after[j]))
            if peak > 0.0:
                best = min(best, (margin * v_max[j] / peak) ** 2)
            kink = max(
                abs(slope[min(i + 1, n - 2), j] - slope[max(i - 1, 0), j]),
                abs(slope[min(i, n - 2), j] - slope[max(i - 2, 0), j]),
            )
            if kink > 0.0:
                best = min(best, (margin * a_max[j] * dt / kink) ** 2)
            t = tangent[i, j]
            if abs(t) > 1e-12:
                width[j] = margin * a_max[j] / abs(t)
                b[j] = -curvature[i, j] / t
            else:
                width[j] = 1e12
                b[j] = 0.0
        for j in range(joints):
            for k in range(joints):
                gap = b[j] - b[k]
                if gap > 0.0:
                    best = min(best, (width[j] + width[k]) / gap)
        x_max[i] = 0.0 if blocked[i] else best
    x = np.empty(n)
    x[n - 1] = 0.0 if stop_at_end else x_max[n - 1]
    for i in range(n - 2, -1, -1):
        best = x_max[i]
        for j in range(joints):
            t = tangent[i, j]
            if abs(t) < 1e-12:
                continue
            # Slow down on half the acceleration: the other half is for the corners and
            # curves met while slowing.
            alpha = -0.5 * margin * a_max[j] / abs(t)
            # Curvature that would help a joint slow down is not counted on: at a corner
            # between samples it is an artefact of the sampling.
            beta = max(-curvature[i, j] / t, 0.0)
            coefficient = 1.0 + 2.0 * h[i] * beta
            if coefficient > 0.0:
                best = min(best, (x[i + 1] - 2.0 * h[i] * alpha) / coefficient)
        x[i] = max(best, 0.0)
    return x, tangent, curvature


_TCP_SPEED = len(CHECK_WORDS)
_IK_OFF = len(CHECK_WORDS) + 1


def _word(code: int) -> str:
    if code < len(CHECK_WORDS):
        return CHECK_WORDS[code]
    return "TCP speed limit" if code == _TCP_SPEED else "table IK off the path"


class PathFollower:
    """Follows one planned path (`emma.motion.paths.Path`) from the state it was planned at.

    path: anything with `length_ft`, `q_at(s)` (..., 20) and `waypoints_ft` (M, 3) (and
    `waypoints_q` (M, 20)). limiter: the controller's limiter (limits, tick, model).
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
        tolerance_ft: float = 1.0 / 12.0,
    ) -> None:
        self.path = path
        self.tolerance_ft = float(tolerance_ft)
        self.failure: str | None = None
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
        self._pending: float | None = None  # progress once the limiter has applied it
        self._hold_ft: float | None = None  # paused: where along the path it comes to rest
        self._bridge: tuple[float, np.ndarray] | None = None  # (s, q11) to slew to
        self._still_s = 0.0
        self._v_max = limiter.velocity_limits[:N_POSITIONING]
        self._a_max = limiter.acceleration_limits[:N_POSITIONING]
        self._spacing = min(_MAX_SPACING_FT, self.tcp_speed_ft_s * limiter.dt)
        self._a_path = self._path_deceleration()
        stop = self.tcp_speed_ft_s**2 / (2.0 * self._a_path)
        self._look_ft = stop + _LOOK_MARGIN_FT
        reach = min(self.length_ft, self._look_ft)
        ahead = np.unique(np.append(np.arange(0.0, reach, self._spacing), reach))
        self._s = np.empty(0)
        self._q = np.empty((0, N_POSITIONING))
        self._off = np.empty(0, dtype=bool)
        self._add(ahead, None)

    def adopt(self, limiter: Limiter) -> PathFollower:
        """Follow under `limiter` (the controller's own: a plan made in another process
        came with a copy of it). Returns self."""
        self.limiter = limiter
        self._v_max = limiter.velocity_limits[:N_POSITIONING]
        self._a_max = limiter.acceleration_limits[:N_POSITIONING]
        return self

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
        q20 = np.asarray(q11)[_EXPAND]
        path = paths.plan_path(ik, q20, np.asarray(target_ft, dtype=float))
        sdot = 0.0
        if np.any(dq11) and path.length_ft > 0:
            _, jacobian = tcp_and_jacobian(ik.model.arm, q20)
            v_tcp = jacobian @ np.asarray(dq11)[:N_POSITIONING]
            ahead = min(float(path.length_ft), 1e-3)
            tangent = np.asarray(path.point_at(ahead)) - np.asarray(path.point_at(0.0))
            norm = float(np.linalg.norm(tangent))
            if norm > 0:
                sdot = max(0.0, float(v_tcp @ tangent) / norm)
        return cls(
            path,
            limiter,
            tcp_speed_ft_s=tcp_speed_ft_s,
            tcp_acceleration_ft_s2=tcp_acceleration_ft_s2,
            sdot_ft_s=sdot,
            ik_error_ft=ik_error_ft,
            tolerance_ft=ik.tolerance_ft,
        )

    # ------------------------------------------------------------------ the profile

    def _path_deceleration(self) -> float:
        """A path deceleration (ft/s²) the joints can always give: half the smallest
        `a / |dq/ds|` over the waypoints, and no more than the TCP acceleration."""
        waypoints_q = getattr(self.path, "waypoints_q", None)
        waypoints_s = getattr(self.path, "waypoints_s", None)
        brake = math.inf
        if waypoints_q is not None and waypoints_s is not None and len(waypoints_s) > 2:
            q10 = np.asarray(waypoints_q)[:, _POSITIONING]
            slope = np.abs(np.diff(q10, axis=0) / np.diff(waypoints_s)[:, None])
            # A joint that hardly moves along the path limits nothing: its ratio is inf.
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                brake = float(np.nanmin(self._a_max / slope))
        return float(min(self.tcp_acceleration_ft_s2, max(0.5 * brake, 0.05)))

    def _add(self, s: np.ndarray, q20: np.ndarray | None) -> None:
        """Append samples at positions `s` (increasing, beyond the last), IK'd if not given."""
        if s.size == 0:
            return
        q20 = np.asarray(self.path.q_at(s) if q20 is None else q20)
        # Where the table IK misses the path, the profile stops the arm short of it.
        error = np.linalg.norm(self.limiter.model.tcp(q20) - self.path.point_at(s), axis=-1)
        self._s = np.concatenate([self._s, s])
        self._q = np.concatenate([self._q, q20[:, _POSITIONING]])
        self._off = np.concatenate([self._off, error > self.tolerance_ft])

    def _profile_at(self, position: float, sdot: float) -> tuple[float, float, float, np.ndarray]:
        """At `position` (ft), for the present speed `sdot`: the profile speed (ft/s), the
        lowest and highest speeds the joints allow next tick, and dq/ds there (10,)."""
        k = min(int(np.searchsorted(self._s, position, side="right")) - 1, len(self._s) - 1)
        k = max(k, 0)
        lo = max(k - 2, 0)
        s = self._s[lo:]
        if len(s) < 3:
            return 0.0, 0.0, 0.0, np.zeros(N_POSITIONING)
        x, tangent, curvature = window_profile(
            s,
            self._q[lo:],
            self._v_max,
            self._a_max,
            self.limiter.dt,
            _PROFILE_MARGIN,
            bool(s[-1] >= self.length_ft),
            self._off[lo:],
        )
        first = k - lo
        # sdot² is linear in s at a constant path acceleration: interpolate between samples.
        nxt = min(first + 1, len(s) - 1)
        step = s[nxt] - s[first]
        f = min(max((position - s[first]) / step, 0.0), 1.0) if step > 0 else 0.0
        profile = math.sqrt(max(x[first] + f * (x[nxt] - x[first]), 0.0))
        # Next tick's speed range from the joint accelerations |q' sddot + q'' sdot²| <= a.
        t, c = tangent[first], curvature[first]
        moving = np.abs(t) > 1e-12
        bound = self._a_max[moving] / np.abs(t[moving])
        shift = c[moving] / t[moving] * sdot * sdot
        lowest = sdot + self.limiter.dt * float(np.max(-bound - shift, initial=-1e6))
        highest = sdot + self.limiter.dt * float(np.min(bound - shift, initial=1e6))
        return profile, max(lowest, 0.0), max(highest, 0.0), t

    # ------------------------------------------------------------------ per tick

    @property
    def stalled(self) -> bool:
        """Short of the end and no progress for `_STALL_S` seconds: the limits hold the
        arm where it is (give the path up)."""
        return self._still_s >= _STALL_S

    @property
    def arrived(self) -> bool:
        """At the end of the path and at rest along it."""
        return self.progress_ft >= self.length_ft and self.sdot_ft_s == 0.0

    @property
    def paused(self) -> bool:
        """Asked to pause: it slows down along the path and rests on it until resumed."""
        return self._hold_ft is not None

    @property
    def holding(self) -> bool:
        """Paused and at rest on the path."""
        return self._hold_ft is not None and self.sdot_ft_s == 0.0 and self._bridge is None

    def pause(self) -> None:
        """Slow down along the path at the path deceleration and rest on it (the TCP stays
        on the path; `resume` goes on from there)."""
        if self._hold_ft is None:
            v = self.sdot_ft_s
            stop = v * v / (2.0 * self._a_path) + v * self.limiter.dt  # the ticks' way to rest
            self._hold_ft = min(self.length_ft, self.progress_ft + stop)

    def resume(self) -> None:
        """Go on along the path after a pause."""
        self._hold_ft = None
        self._still_s = 0.0

    def request(
        self, q11: np.ndarray, dq11: np.ndarray, speed_scale: float, margins_now: np.ndarray
    ) -> tuple[np.ndarray, tuple[str, ...]]:
        """The joint velocity (11,) rad/s for this tick, and notes on what slowed it."""
        limiter = self.limiter
        dt = limiter.dt
        L = self.length_ft
        if self._bridge is not None:
            s_target, q_target = self._bridge
            if np.max(np.abs(q11 - q_target)) < 1e-12 and np.max(np.abs(dq11)) < 1e-9:
                self.progress_ft, self._bridge = s_target, None  # landed on the path
            else:
                self._pending = self.progress_ft
                v = self._slew(q11, q_target, self.tcp_speed_ft_s * speed_scale)
                return v, ("path follower: the limiter holds the arm off the path; rejoining",)
        s, sdot = self.progress_ft, self.sdot_ft_s
        profile, lowest, highest, _ = self._profile_at(s, sdot)
        cap = self.tcp_speed_ft_s * speed_scale
        stop_at = L if self._hold_ft is None else max(self._hold_ft, s)
        end = float(stopping_speed(stop_at - s, self._a_path, dt))
        # Never slower than a creep short of the end: where the table IK jumps between arm
        # shapes the profile falls to zero, and a creep lets the limiter bridge the jump.
        wish = min(cap, sdot + self.tcp_acceleration_ft_s2 * dt, profile)
        creep = min(_CREEP_FT_S, cap) if self._hold_ft is None else 0.0
        desired = max(0.0, min(max(wish, creep), end))
        notes: tuple[str, ...] = ()
        if profile < min(cap, end) and desired == profile:
            notes = ("path slowed by joint velocity and acceleration limits",)
        # The wish first, alone: most ticks it passes. Else candidates mostly below it and
        # a few above: where the path bends, a joint may not slow down as fast as the wish
        # asks, only go on.
        below = np.linspace(desired, min(desired, lowest), _CANDIDATES - 3)
        above = np.linspace(desired, max(desired, min(highest, cap)), 4)[1:]
        for speeds in (below[:1], np.concatenate([below, above])):
            s_next = np.minimum(s + speeds * dt, L)
            V, codes = self._candidates(s_next, q11, dq11, cap, margins_now)
            if codes[0] == 0:
                break
        if codes[0] == _IK_OFF:
            return self._fail(s, q11, s_next[0]), ()
        # Standing still is no way along the path unless the wish is to stand still.
        ok = (codes == 0) & ((speeds > 0) | (desired == 0.0))
        n_below = min(len(below), len(speeds))
        if ok[:n_below].any():
            i = int(np.argmax(ok[:n_below]))
            if i > 0:
                notes = (*notes, f"path slowed by {_word(int(codes[0]))}")
        elif ok.any():
            i = int(np.argmax(ok))
            notes = (*notes, f"path kept faster by {_word(int(codes[0]))}")
        else:
            # Nothing keeps to the path (a jump of the table IK between arm shapes, or a
            # re-plan the joints cannot turn into at once): slew in joint space, within the
            # limits, to the nearest point ahead on the path, and go on from there.
            moving = np.flatnonzero(speeds[:n_below] > 0)
            i = int(moving[-1]) if moving.size else n_below - 1
            if codes[i] == _IK_OFF:
                return self._fail(s, q11, s_next[i]), ()
            s_target = float(L if L - s_next[i] < 1e-9 else s_next[i])
            q_target = np.array(q11, dtype=float)
            q_target[:N_POSITIONING] = q11[:N_POSITIONING] + V[i, :N_POSITIONING] * dt
            self._bridge = (s_target, q_target)
            self._pending = s
            self.sdot_ft_s = 0.0
            v = self._slew(q11, q_target, cap)
            word = _word(int(codes[i]))
            return v, (*notes, f"path follower: {word} holds the arm off the path; rejoining")
        if L - s_next[i] < 1e-9:
            s_next[i] = L  # arrival, not a rounding error short of it
        self._pending = float(s_next[i])
        return V[i], notes

    def _fail(self, s: float, q11: np.ndarray, at: float) -> np.ndarray:
        """Give the path up where the table IK misses it: say so, ask for a stop."""
        self.failure = (
            f"path given up {s:.2f} ft along its {self.length_ft:.2f} ft: the table IK "
            f"misses the path by more than {self.tolerance_ft * 12:.2f} in at {at:.2f} ft"
        )
        self._pending = s
        return np.zeros(N_INDEPENDENT)

    def _slew(self, q11: np.ndarray, q_target: np.ndarray, cap: float) -> np.ndarray:
        """Joint-space slew (11,) rad/s to `q_target`, slowed so that the TCP keeps within
        `cap` ft/s (its velocity from the Jacobian)."""
        limiter = self.limiter
        v = slew_velocity(
            q11, q_target, limiter.velocity_limits, limiter.acceleration_limits, limiter.dt
        )
        _, jacobian = tcp_and_jacobian(limiter.model.arm, q11[_EXPAND])
        speed = float(np.linalg.norm(jacobian @ v[:N_POSITIONING]))
        return v * (cap / speed) if speed > cap else v

    def _candidates(
        self,
        s_next: np.ndarray,
        q11: np.ndarray,
        dq11: np.ndarray,
        cap: float,
        margins_now: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint velocities `(K, 11)` that land on the path at `s_next` `(K,)` next tick and
        the limiter's codes for them (`len(CHECK_WORDS)`: over the TCP speed `cap`). The
        look-ahead samples ride along in the same IK query."""
        limiter = self.limiter
        dt = limiter.dt
        L = self.length_ft
        last = float(self._s[-1])
        reach = min(L, self.progress_ft + self._look_ft)
        new = np.arange(last + self._spacing, reach + self._spacing, self._spacing)
        new = np.unique(np.minimum(new[:_MAX_NEW_SAMPLES], L))
        new = new[new > last]
        q_all = np.asarray(self.path.q_at(np.concatenate([s_next, new])))
        self._add(new, q_all[len(s_next) :])
        V = np.empty((len(s_next), N_INDEPENDENT))
        V[:, :N_POSITIONING] = (q_all[: len(s_next), _POSITIONING] - q11[:N_POSITIONING]) / dt
        gripper = float(dq11[-1])
        step = float(limiter.acceleration_limits[-1]) * dt
        V[:, -1] = math.copysign(max(abs(gripper) - step, 0.0), gripper)
        codes = limiter.check(q11, dq11, V, margins_now)
        # The TCP is the path's only where the IK is exact: hold its speed as well.
        tcp = limiter.model.tcp(np.concatenate([q11[None], q11 + V * dt])[:, _EXPAND])
        tcp_speed = np.linalg.norm(tcp[1:] - tcp[0], axis=-1) / dt
        too_fast = (codes == 0) & (tcp_speed > cap * (1 + 1e-9))
        codes = np.where(too_fast, _TCP_SPEED, codes)
        missed = np.linalg.norm(tcp[1:] - self.path.point_at(s_next), axis=-1)
        return V, np.where(missed > self.tolerance_ft, _IK_OFF, codes)

    def advance(self, q11: np.ndarray) -> None:
        """Commit the progress of the tick whose request the limiter has applied."""
        if self._pending is None:
            return
        s = self.progress_ft
        s_next = self._pending
        self._pending = None
        self.progress_ft = s_next
        self.sdot_ft_s = (s_next - s) / self.limiter.dt
        resting = self.arrived or self.holding
        self._still_s = 0.0 if s_next > s or resting else self._still_s + self.limiter.dt
