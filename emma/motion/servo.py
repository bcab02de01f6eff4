"""Servo jogging: the TCP pushed along by the operator's hand, tick by tick, on the table IK.

A jog is a stream of TCP velocities (a twist without rotation: the table IK answers the
TCP's position, and the wrist's angles are part of that answer). Each tick `ServoJog`:

1. takes the latest command while it is fresh (`timeout_s`, the dead-man: a command not
   refreshed lapses and the jog decelerates to rest), in the tank frame (x, y, z), the tool
   frame (as the gripper stood when the jog began) or round the mast (radial, around,
   vertical: the around rate keeps the radius);
2. moves its TCP reference towards it at no more than `acceleration_ft_s2`, within the TCP
   speed limit times the operator's speed scale;
3. looks ahead along the motion (`_Lookahead`: samples of the table IK out to the stopping
   distance and a margin) for the first point the table cannot serve legally: the edge of
   the table's workspace, the tank, its contents, a joint limit, or a seam where the
   table's answers switch arm shape; the reference slows so that it stops short of it, and
   says why (a seam is never crossed: the jog stops in front of it);
4. asks, for the reference's next point, the table IK's configuration (continuous along the
   motion: the IK is a fixed function of the target, the mast carried past +-180 deg as an
   angle, not wrapped) and offers the joint velocity that lands there to the limiter's
   check; where the limiter would bend it (a velocity, acceleration or clearance limit),
   shorter steps along the same direction are tried and the longest that passes unchanged
   is taken, so the TCP stays on its line; only where none passes does it brake in joint
   space (the limiter's own stop) and start its line again from where the arm is.

A start configuration that is not the table's answer for its TCP (after teleop) is blended
out over the first `BLEND_FT` feet of the jog, as a planned path does (`emma.motion.paths`):
the TCP still moves along the command.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np

from emma.arm.clearance import clearance as clearance_of
from emma.arm.clearance import surface_name
from emma.arm.kinematics import tcp_and_jacobian, tcp_frame
from emma.arm.spec import (
    FIRST_JOINT_OF_INDEPENDENT,
    INDEPENDENT_JOINT_NAMES,
    INDEPENDENT_OF_JOINT,
    LINK_NAMES,
    N_INDEPENDENT,
    N_POSITIONING,
)
from emma.errors import CommandError
from emma.ik._ik_kernels import STATUS_FULL, STATUS_PARTIAL, STATUS_SEAM
from emma.ik.answers import IKResult
from emma.motion.follower import _PROFILE_MARGIN, window_profile
from emma.motion.limiter import CHECK_WORDS, Limiter, stopping_speed
from emma.motion.paths import _blend

if TYPE_CHECKING:
    from emma.ik.table_ik import TableIK

Frame = Literal["tank", "tool", "cylindrical"]
FRAMES: tuple[Frame, ...] = ("tank", "tool", "cylindrical")
"""Frames of a servo command: the tank's (x, y, z), the gripper's as the jog began, and
round the mast (radial, around, vertical)."""

BLEND_FT = 2.0
"""A start configuration other than the table's answer is blended out over this many feet
of the jog (as a planned path's is)."""
JUMP_DEG = 10.0
"""Neighbouring look-ahead samples (at most a few hundredths of a foot apart) whose answers
differ by more than this in a joint other than the mast lie across a seam of the table."""
MARGIN_FT = 0.02
"""The jog stops this far short of the first point the table cannot serve (ft)."""
_LOOK_SAMPLES = 48
"""Samples of the table IK per look-ahead at most (one batched query)."""
_LOOK_CHUNK = 2
"""Samples per IK query of the look-ahead beyond the reached cells (it stops at the first
one not served)."""
_IN_CELLS = np.array([STATUS_FULL, STATUS_PARTIAL, STATUS_SEAM])
"""Where the raw interpolation lies inside the reached cells."""
_SPACING_FT = 0.015
"""Spacing of the look-ahead's samples (ft): a tick's travel at the TCP speed limit."""
_LOOK_EXTRA_FT = 0.25
"""The look-ahead reaches this much further than the stopping distance (ft)."""
_SAME_DIRECTION = math.cos(math.radians(2.0))
"""A look-ahead serves later ticks while the motion keeps within 2 deg of its direction."""
_FAN = (0.98, 0.95, 0.9, 0.8, 0.65, 0.5, 0.35, 0.2, 0.1, 0.05, 0.0)
"""Fractions of the wished step tried when the limiter would bend the whole one."""
_COAST = (1.0, 0.9, 0.8)
"""Fractions of the present velocity tried when no shorter step passes (the joints cannot
slow down as fast as the wish)."""
_UNSERVED = len(CHECK_WORDS)
"""A candidate's point the table does not answer legally."""
_SEAM = len(CHECK_WORDS) + 1
"""A candidate's step that jumps across a seam of the table."""
_WORDS = {
    "velocity limit": "the joints' velocity limits",
    "acceleration limit": "the joints' acceleration limits",
    "at limit": "a joint at its limit",
    "joint limit braking": "braking for a joint limit",
}
"""The limiter's words as a jog's reason."""
_SNAP_RAD = 1e-5
"""A joint this near its limit is held there (rad; 0.2 mil of TCP per foot of lever)."""
_AGAINST_FT = 0.03
"""An answer this near the legal clearance is held by that surface (ft)."""
_REST_FT_S = 1e-9
_POSITIONING = list(FIRST_JOINT_OF_INDEPENDENT[:N_POSITIONING])
_EXPAND = list(INDEPENDENT_OF_JOINT)


class Twist(NamedTuple):
    """One servo command: the TCP's velocity `linear_ft_s` (3,) in `frame`, and the
    gripper's opening rate (rad/s; the jaws, not the wrist)."""

    linear_ft_s: np.ndarray
    frame: Frame
    gripper_rad_s: float


def parse_twist(linear_ft_s: object, frame: object, gripper_rad_s: object) -> Twist:
    """A checked `Twist`: 3 finite numbers, a known frame, a finite gripper rate.

    Raises `CommandError` saying what is wrong and what is allowed.
    """
    if frame not in FRAMES:
        raise CommandError(f"frame must be one of {', '.join(FRAMES)}; got {frame!r}")
    try:
        v = np.array(linear_ft_s, dtype=float).reshape(-1)
        rate = float(gripper_rad_s)  # type: ignore[arg-type]
    except (TypeError, ValueError) as error:
        raise CommandError(
            f"a servo command is 3 numbers (ft/s) and a gripper rate (rad/s): {error}"
        ) from None
    if v.shape != (3,):
        raise CommandError(f"a servo command's velocity is 3 numbers (ft/s); got {v.size}")
    if not (np.all(np.isfinite(v)) and math.isfinite(rate)):
        raise CommandError("a servo command holds NaN or infinite values: rejected")
    v.flags.writeable = False
    return Twist(v, frame, rate)


_After = tuple[tuple[np.ndarray, np.ndarray] | None, str | None, np.ndarray]
"""The jog's state a `request` leaves: the pending step, held, q_before."""


class _Planned(NamedTuple):
    """A `request` made ahead (`ServoJog.prefetch`): its answer and the jog's state after
    it (pending step, held, q_before)."""

    answer: tuple[np.ndarray, tuple[str, ...]]
    after: _After


class Look(NamedTuple):
    """A look-ahead from `origin_ft` along the unit `direction`: the samples `s_ft` (n,)
    ft from the origin and the speed² each allows (`sdot2`, the joints' velocity and
    acceleration limits along the table's answers, slowing in time for what lies ahead);
    the table serves every point up to `clear_ft`, and `blocked` says what stops it there
    (None: nothing up to `s_ft[-1]`)."""

    origin_ft: np.ndarray
    direction: np.ndarray
    s_ft: np.ndarray
    q10: np.ndarray
    sdot2: np.ndarray
    clear_ft: float
    blocked: str | None

    def along(self, point: np.ndarray) -> float:
        """How far `point` lies along the look-ahead (ft)."""
        return float((point - self.origin_ft) @ self.direction)

    def speed_at(self, along: float) -> float:
        """The fastest TCP speed the joints allow at `along` ft (ft/s)."""
        return math.sqrt(max(float(np.interp(along, self.s_ft, self.sdot2)), 0.0))

    def slope_at(self, along: float) -> np.ndarray:
        """dq/ds (10,) rad/ft of the table's answers at `along` ft."""
        k = int(np.clip(np.searchsorted(self.s_ft, along, side="right") - 1, 0, len(self.s_ft) - 2))
        h = self.s_ft[k + 1] - self.s_ft[k]
        return (self.q10[k + 1] - self.q10[k]) / h


class ServoJog:
    """One jog (robotic mode): the TCP reference pushed by fresh servo commands.

    ik: the table IK; limiter: the controller's. q11, dq11: the commanded state at the
    start (rad, rad/s); now: clock time (s). speed_ft_s: the TCP speed limit (times the
    speed scale each tick); acceleration_ft_s2: how fast the reference's velocity changes;
    timeout_s: a command older than this has lapsed. Raises `CommandError` when the arm's
    TCP is not where the table answers (nothing moves).
    """

    def __init__(
        self,
        ik: TableIK,
        limiter: Limiter,
        q11: np.ndarray,
        dq11: np.ndarray,
        now: float,
        *,
        speed_ft_s: float,
        acceleration_ft_s2: float,
        timeout_s: float,
    ) -> None:
        self.ik = ik
        self.limiter = limiter
        self.speed_ft_s = float(speed_ft_s)
        self.acceleration_ft_s2 = float(acceleration_ft_s2)
        self.timeout_s = float(timeout_s)
        q20 = np.asarray(q11, dtype=float)[_EXPAND]
        tcp, jacobian = tcp_and_jacobian(ik.model.arm, q20)
        self.reference_ft = np.array(tcp, dtype=float)
        self.velocity_ft_s = np.asarray(jacobian @ np.asarray(dq11)[:N_POSITIONING], dtype=float)
        self.travelled_ft = 0.0
        self.twist: Twist | None = None
        self.command_time = -math.inf
        self.messages = 0
        self.held: str | None = None
        self._tool_rotation: np.ndarray | None = None
        self._look: Look | None = None
        self._pending: tuple[np.ndarray, np.ndarray] | None = None
        self._planned: tuple[tuple[object, ...], _Planned] | None = None
        self._mast = 0.0
        self._offset = np.zeros(N_POSITIONING)
        self._blend_from = 0.0
        self._start_on(q11)

    # ------------------------------------------------------------------ commands

    def command(self, twist: Twist, now: float) -> None:
        """The operator's latest command (refreshes the dead-man)."""
        previous = self.twist
        if twist.frame == "tool" and (previous is None or previous.frame != "tool"):
            q20 = self._q_reference()
            self._tool_rotation = tcp_frame(self.ik.model.arm, q20)[:3, :3].copy()
        self.twist = twist
        self.command_time = float(now)
        self.messages += 1

    def fresh(self, now: float) -> bool:
        """A command came within `timeout_s`."""
        return self.twist is not None and now - self.command_time <= self.timeout_s

    def wish_ft_s(self, now: float) -> np.ndarray:
        """The commanded TCP velocity (3,) ft/s in the tank frame (zero once lapsed)."""
        twist = self.twist
        if twist is None or not self.fresh(now):
            return np.zeros(3)
        v = np.asarray(twist.linear_ft_s, dtype=float)
        if twist.frame == "tool":
            assert self._tool_rotation is not None
            return np.asarray(self._tool_rotation @ v)
        if twist.frame == "cylindrical":
            x, y = self.reference_ft[:2]
            r = math.hypot(x, y)
            radial = np.array([x / r, y / r, 0.0]) if r > 1e-9 else np.array([1.0, 0.0, 0.0])
            around = np.array([-radial[1], radial[0], 0.0])
            return v[0] * radial + v[1] * around + v[2] * np.array([0.0, 0.0, 1.0])
        return v

    @property
    def let_go(self) -> bool:
        """The latest command asks for no motion (the operator let go)."""
        twist = self.twist
        return twist is None or not (np.any(twist.linear_ft_s) or twist.gripper_rad_s)

    def gripper_rate(self, now: float) -> float:
        twist = self.twist
        return 0.0 if twist is None or not self.fresh(now) else float(twist.gripper_rad_s)

    def at_rest(self, dq11: np.ndarray) -> bool:
        """The reference and the joints are still."""
        return float(np.linalg.norm(self.velocity_ft_s)) <= _REST_FT_S and not np.any(dq11)

    # ------------------------------------------------------------------ per tick

    def request(
        self,
        q11: np.ndarray,
        dq11: np.ndarray,
        speed_scale: float,
        margins_now: np.ndarray,
        now: float,
    ) -> tuple[np.ndarray, tuple[str, ...]]:
        """The joint velocity (11,) rad/s for this tick, and notes on what shaped it."""
        planned, self._planned = self._planned, None
        if planned is not None and planned[0] == self._request_key(
            q11, dq11, speed_scale, margins_now, now
        ):
            self._pending, self.held, self._q_before = planned[1].after
            return planned[1].answer
        return self._request(q11, dq11, speed_scale, margins_now, now)

    def _request(
        self,
        q11: np.ndarray,
        dq11: np.ndarray,
        speed_scale: float,
        margins_now: np.ndarray,
        now: float,
    ) -> tuple[np.ndarray, tuple[str, ...]]:
        limiter = self.limiter
        dt = limiter.dt
        self._q_before = np.asarray(q11, dtype=float).copy()
        v_next = self._next_velocity(now, speed_scale)
        speed = float(np.linalg.norm(v_next))
        held: str | None = None
        if speed > _REST_FT_S:
            direction = v_next / speed
            look = self._look_ahead(direction, speed)
            along = look.along(self.reference_ft)
            if look.blocked is not None:
                ahead = look.clear_ft - along - MARGIN_FT
                allowed = float(stopping_speed(ahead, self.acceleration_ft_s2, dt))
                if speed >= allowed:
                    v_next, speed, held = direction * allowed, allowed, look.blocked
            allowed = min(look.speed_at(along), self._stop_inside(q11, look.slope_at(along)))
            if speed > allowed:
                # The joints' limits along the table's answers (a cell edge where their
                # slope turns, a joint near its speed limit): slower, on the same line.
                v_next = direction * allowed
                held = held or "slowed by the joints' limits along the table's answers"
        else:
            v_next = np.zeros(3)
        gripper = self.gripper_rate(now)
        V, codes, points = self._candidates(q11, dq11, v_next, gripper, margins_now)
        ok = np.flatnonzero(codes == 0)
        notes: tuple[str, ...] = ()
        if ok.size:
            i = int(ok[0])
            if i > 0:
                word = self._word(int(codes[0]), q11)
                held = held or word
                notes = (f"jog slowed by {word}",)
            self._pending = (points[i], V[i])
            self.held = held
            return V[i], notes
        # Nothing keeps to the line: brake in joint space (the limiter's stop) and start the
        # line again from wherever the arm comes to.
        word = self._word(int(codes[0]), q11)
        self.held = held or word
        self._pending = None
        brake = limiter.brake(dq11)
        brake[-1] = gripper if abs(gripper) > 0 else brake[-1]
        return brake, (f"jog braking off its line: {word}",)

    def _next_velocity(self, now: float, speed_scale: float) -> np.ndarray:
        """The reference's velocity (3,) ft/s for the tick at `now`: towards the command,
        within the speed cap and the servo's acceleration."""
        cap = self.speed_ft_s * speed_scale
        wish = self.wish_ft_s(now)
        speed = float(np.linalg.norm(wish))
        if speed > cap:
            wish = wish * (cap / speed)
        step = self.acceleration_ft_s2 * self.limiter.dt
        change = wish - self.velocity_ft_s
        size = float(np.linalg.norm(change))
        return self.velocity_ft_s + (change if size <= step else change * (step / size))

    def prefetch(
        self,
        q11: np.ndarray,
        dq11: np.ndarray,
        speed_scale: float,
        margins_now: np.ndarray,
        now: float,
    ) -> None:
        """In the slack after a tick (its state published): the next tick's `request`,
        made now from the very inputs it will have (the commanded state, the speed scale,
        the margins, the command held), so that the tick finds it ready. `request` uses it
        only when every input is bitwise the same (a new command, a stop, a reset or a
        lapse of the dead-man make it compute afresh): the tick's answer is the same
        either way, only sooner."""
        key = self._request_key(q11, dq11, speed_scale, margins_now, now)
        saved: _After = (self._pending, self.held, self._q_before)
        self._planned = None
        try:
            answer = self._request(q11, dq11, speed_scale, margins_now, now)
            after: _After = (self._pending, self.held, self._q_before)
        finally:
            self._pending, self.held, self._q_before = saved
        self._planned = (key, _Planned(answer, after))

    def drop_plan(self) -> None:
        """Forget a request made ahead (the next tick computes its own)."""
        self._planned = None

    def _request_key(
        self,
        q11: np.ndarray,
        dq11: np.ndarray,
        speed_scale: float,
        margins_now: np.ndarray,
        now: float,
    ) -> tuple[object, ...]:
        """Everything `request` reads: its inputs and the jog's own state."""
        return (
            np.asarray(q11, dtype=float).tobytes(),
            np.asarray(dq11, dtype=float).tobytes(),
            float(speed_scale),
            np.asarray(margins_now, dtype=float).tobytes(),
            self.fresh(now),
            None if self.twist is None else self.twist.linear_ft_s.tobytes(),
            None if self.twist is None else (self.twist.frame, self.twist.gripper_rad_s),
            None if self._tool_rotation is None else self._tool_rotation.tobytes(),
            self.reference_ft.tobytes(),
            self.velocity_ft_s.tobytes(),
            self.travelled_ft,
            self._offset.tobytes(),
            self._blend_from,
            self._mast,
        )

    def advance(self, q11: np.ndarray, dq11: np.ndarray) -> None:
        """Commit the tick whose request the limiter has applied (`q11` the new commanded
        joints): the reference moves to its next point, or, where the limiter braked off the
        line, to the arm's TCP."""
        dt = self.limiter.dt
        pending, self._pending = self._pending, None
        if pending is not None:
            point, V = pending
            expected = self._q_before + V * dt
            if float(np.max(np.abs(expected[:N_POSITIONING] - q11[:N_POSITIONING]))) <= 1e-9:
                self.travelled_ft += float(np.linalg.norm(point - self.reference_ft))
                self.velocity_ft_s = (point - self.reference_ft) / dt
                self.reference_ft = np.array(point, dtype=float)
                self._mast = self._unwrap(point)
                return
        q20 = np.asarray(q11, dtype=float)[_EXPAND]
        tcp, jacobian = tcp_and_jacobian(self.ik.model.arm, q20)
        self.travelled_ft += float(np.linalg.norm(tcp - self.reference_ft))
        self.velocity_ft_s = np.asarray(jacobian @ np.asarray(dq11)[:N_POSITIONING], dtype=float)
        self.reference_ft = np.array(tcp, dtype=float)
        self._look = None
        self._start_on(q11, check=False)

    # ------------------------------------------------------------------ pieces

    def _start_on(self, q11: np.ndarray, *, check: bool = True) -> None:
        """The reference's mast angle and the blend from the arm's configuration `q11`."""
        q11 = np.asarray(q11, dtype=float)
        self._q_before = q11.copy()
        self._mast = float(q11[0])
        if self.ik.is_plane:
            # The plane's mast is the TCP's azimuth, carried from the arm's angle.
            self._mast = self._unwrap(self.reference_ft)
        answer = self._solve(self.reference_ft[None], 0.0, np.zeros(N_POSITIONING))
        if check and not bool(answer.ok[0]):
            raise CommandError(
                "jogging needs the TCP inside the table's workspace; at "
                f"{_point(self.reference_ft)} the table answers {str(answer.reason[0])!r}: "
                "move there with a robotic target or teleop first"
            )
        # The IK adds the offset to its raw interpolation before refining: from the arm's
        # own configuration, whose TCP is the target, the refinement moves nothing.
        offset = q11[:N_POSITIONING] - np.asarray(answer.raw_q[0])[_POSITIONING]
        offset[0] = math.remainder(float(offset[0]), 2 * math.pi)
        self._offset = offset if bool(answer.ok[0]) else np.zeros(N_POSITIONING)
        self._blend_from = self.travelled_ft

    def _unwrap(self, point: np.ndarray) -> float:
        """The azimuth of `point` (rad) nearest the reference's mast angle."""
        azimuth = math.atan2(float(point[1]), float(point[0]))
        return self._mast + math.remainder(azimuth - self._mast, 2 * math.pi)

    def _q_reference(self) -> np.ndarray:
        answer = self._solve(self.reference_ft[None], self.travelled_ft, self._offset)
        return np.asarray(answer.q[0])

    def _solve(
        self,
        points: np.ndarray,
        travelled_ft: float | np.ndarray,
        offset: np.ndarray,
        *,
        refine: bool = True,
    ) -> IKResult:
        """The table IK at `points` (K, 3), the blend's weight after `travelled_ft`."""
        weight = _blend(np.asarray(travelled_ft, dtype=float) - self._blend_from, BLEND_FT)
        weight = np.broadcast_to(weight, (len(points),))
        mast = None
        if self.ik.is_plane:
            mast = np.array([self._unwrap(p) for p in points])
        if len(points) == 1:
            # One target (most ticks' only query): the IK's scalar fast path.
            one = self.ik.solve(
                np.array(points[0], dtype=float),
                refine,
                mast=None if mast is None else np.array(mast[0]),
                offset_q10=np.asarray(weight[0] * offset, dtype=float),
            )
            return IKResult(
                q=one.q[None],
                error_ft=one.error_ft[None],
                nearest_ft=one.nearest_ft[None],
                raw_q=one.raw_q[None],
                refined=one.refined,
                code=one.code[None],
                status=one.status[None],
                hull_distance_ft=one.hull_distance_ft[None],
            )
        offset_q10 = weight[:, None] * offset[None, :]
        return self.ik.solve(points, refine, mast=mast, offset_q10=offset_q10)

    def _look_ahead(self, direction: np.ndarray, speed: float) -> Look:
        """What lies along `direction` from the reference: the table's answers sampled out
        past the stopping distance, the first point it does not serve (or a seam), and
        the speed profile the joints allow over them."""
        limiter = self.limiter
        dt = limiter.dt
        need = speed * speed / (2.0 * self.acceleration_ft_s2) + 2.0 * speed * dt
        look = self._look
        if look is not None and float(look.direction @ direction) >= _SAME_DIRECTION:
            along = look.along(self.reference_ft)
            if look.blocked is not None or along + need + _LOOK_EXTRA_FT / 2 <= look.s_ft[-1]:
                return look
        reach = need + MARGIN_FT + _LOOK_EXTRA_FT
        n = int(min(max(math.ceil(reach / _SPACING_FT), 4), _LOOK_SAMPLES))
        distances = reach * np.arange(1, n + 1) / n
        points = self.reference_ft + distances[:, None] * direction
        # The samples inside the reached cells in one query (the raw interpolation, cheap
        # even outside, says which); beyond them two a query up to the first not served:
        # an answer beyond the workspace costs a nearest-point search (milliseconds), and
        # one is enough.
        status = np.asarray(self._solve(points, self.travelled_ft + distances, self._offset,
                                        refine=False).status)  # fmt: skip
        cells = np.isin(status, _IN_CELLS)
        inside = n if cells.all() else int(np.argmin(cells))
        bounds = [
            0,
            *([inside] if 0 < inside < n else []),
            *range(inside + _LOOK_CHUNK, n, _LOOK_CHUNK),
            n,
        ]
        q10 = np.empty((n + 1, N_POSITIONING))
        q10[0] = self._q_before[:N_POSITIONING]
        q20: list[np.ndarray] = []
        k, jumped, reason = n, False, ""
        for lo, hi in itertools.pairwise(bounds):
            answers = self._solve(points[lo:hi], self.travelled_ft + distances[lo:hi], self._offset)
            q10[lo + 1 : hi + 1] = self._q10(answers)
            q20.extend(np.asarray(answers.q))
            turn = np.abs(q10[lo + 1 : hi + 1] - q10[lo:hi])[:, 1:]
            jump = np.max(turn, axis=-1) > math.radians(JUMP_DEG)
            bad = ~np.asarray(answers.ok) | jump
            if bad.any():
                first = int(np.argmax(bad))
                k, jumped, reason = lo + first, bool(jump[first]), str(answers.reason[first])
                break
        blocked_at = np.zeros(n + 1, dtype=bool)
        blocked: str | None = None
        clear = float(distances[-1])
        if k < n:
            blocked_at[k + 1 :] = True
            clear = float(distances[k - 1]) if k > 0 else 0.0
            if jumped:
                blocked = (
                    f"a seam of the table at {_point(points[k])}: the arm would switch shape "
                    "there, so the jog stops in front of it (go round it)"
                )
            else:
                # What holds the arm there: the last served sample's arm (the nearest to
                # it), else the answer's own (its nearest reachable point's).
                last = q20[k - 1] if k > 0 else self._q_reference()
                blocked = self._why_not(points[k], np.asarray(last), q20[k], reason)
            q10[k + 1 :] = q10[k]  # no slope into what is not served: the edge stops it
        s_ft = np.concatenate([[0.0], distances])
        sdot2 = window_profile(
            s_ft,
            np.ascontiguousarray(q10),
            np.ascontiguousarray(limiter.velocity_limits[:N_POSITIONING]),
            np.ascontiguousarray(limiter.acceleration_limits[:N_POSITIONING]),
            dt,
            _PROFILE_MARGIN,
            False,
            blocked_at,
        )[0]
        look = Look(self.reference_ft.copy(), direction.copy(), s_ft, q10, sdot2, clear, blocked)
        self._look = look
        return look

    def _q10(self, answers: IKResult) -> np.ndarray:
        """The answers' positioning joints `(K, 10)`; a joint the arm holds within
        `_SNAP_RAD` of a limit stays where it is when they ask it on towards the limit: the
        table holds a joint on its limit, and creeping the last 1e-6 rad would have the
        limiter brake the whole arm (its stop would pass the limit by as much)."""
        q10 = np.array(np.asarray(answers.q)[:, _POSITIONING], dtype=float)
        q = self._q_before[:N_POSITIONING]
        lower = self.limiter.lower[:N_POSITIONING]
        upper = self.limiter.upper[:N_POSITIONING]
        held = ((upper - q < _SNAP_RAD) & (q10 > q)) | ((q - lower < _SNAP_RAD) & (q10 < q))
        return np.where(held, q, q10)

    def _stop_inside(self, q11: np.ndarray, slope: np.ndarray) -> float:
        """The fastest TCP speed (ft/s) from which the limiter's proportional stop, with the
        joints moving at `slope` (10,) rad/ft of TCP travel, still ends inside every joint's
        limits: joint j stops after sdot² |slope_j| max_k(|slope_k| / a_k) / 2 rad."""
        limiter = self.limiter
        q = np.asarray(q11, dtype=float)[:N_POSITIONING]
        rate = np.abs(slope)
        M = float(np.max(rate / limiter.acceleration_limits[:N_POSITIONING]))
        if M <= 0.0:
            return math.inf
        room = np.where(
            slope > 0, limiter.upper[:N_POSITIONING] - q, q - limiter.lower[:N_POSITIONING]
        )
        moving = (rate > 1e-9) & (room >= _SNAP_RAD)  # nearer, the joint is held (`_q10`)
        if not moving.any():
            return math.inf
        bound = 2.0 * _PROFILE_MARGIN * np.maximum(room[moving], 0.0) / (rate[moving] * M)
        return math.sqrt(float(np.min(bound)))

    def _why_not(self, point: np.ndarray, last: np.ndarray, q20: np.ndarray, reason: str) -> str:
        """What stops the jog at `point`, in the operator's words: the surface that the arm
        `last` (20,) comes up against there, else the joints at their limits in the
        table's answer `q20` (20,) (or its nearest reachable point's)."""
        model = self.ik.model
        c = clearance_of(model, np.stack([last, q20]))
        legal = model.arm.tank_clearance_ft
        near = int(np.argmin(c.tank_ft))
        c = clearance_of(model, [last, q20][near])
        if float(c.tank_ft) < legal + _AGAINST_FT:
            surface = surface_name(model.tank, int(c.tank_surface))
            link = LINK_NAMES[int(c.tank_link)]
            return f"the {surface} ({link} at the legal clearance, {legal:.2f} ft)"
        if float(c.self_ft) < model.arm.self_clearance_ft + _AGAINST_FT:
            return "the arm's own links (the legal self clearance)"
        lower, upper = model.independent_lower, model.independent_upper
        q11 = (q20 @ model.coupling_matrix) / model.coupling_matrix.sum(axis=0)
        at = np.flatnonzero((q11 <= lower + 1e-6) | (q11 >= upper - 1e-6))
        at = at[at < N_POSITIONING]
        edge = "the edge of the table's workspace" if reason == "out of workspace" else reason
        if at.size:
            names = ", ".join(INDEPENDENT_JOINT_NAMES[j] for j in at)
            return f"{edge} near {_point(point)} ({names} at its limit)"
        return f"{edge} near {_point(point)}"

    def _candidates(
        self,
        q11: np.ndarray,
        dq11: np.ndarray,
        v_next: np.ndarray,
        gripper_rad_s: float,
        margins_now: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint velocities `(K, 11)` for next points along the wish, then shorter ones, then
        coasting on; the limiter's codes `(K,)` (an unserved point: `len(CHECK_WORDS)`);
        the points `(K, 3)`."""
        first = self._check(q11, dq11, v_next[None], gripper_rad_s, margins_now)
        if first[1][0] == 0:
            return first
        scales = [v_next * f for f in _FAN] + [self.velocity_ft_s * f for f in _COAST]
        rest = self._check(q11, dq11, np.array(scales), gripper_rad_s, margins_now)
        return tuple(np.concatenate([a, b]) for a, b in zip(first, rest, strict=True))  # type: ignore[return-value]

    def _check(
        self,
        q11: np.ndarray,
        dq11: np.ndarray,
        velocities: np.ndarray,
        gripper_rad_s: float,
        margins_now: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        limiter = self.limiter
        dt = limiter.dt
        points = self.reference_ft + velocities * dt
        steps = np.linalg.norm(points - self.reference_ft, axis=-1)
        answers = self._solve(points, self.travelled_ft + steps, self._offset)
        V = np.empty((len(points), N_INDEPENDENT))
        V[:, :N_POSITIONING] = (self._q10(answers) - q11[:N_POSITIONING]) / dt
        if gripper_rad_s:
            V[:, -1] = gripper_rad_s
        else:
            g = float(dq11[-1])
            V[:, -1] = math.copysign(
                max(abs(g) - float(limiter.acceleration_limits[-1]) * dt, 0), g
            )
        codes = limiter.check(q11, dq11, V, margins_now)
        # A step that turns a joint further than a seam's jump is one: never taken, even
        # where the limiter would slow it down to a crawl through it.
        turn = np.abs(V[:, 1:N_POSITIONING]) * dt
        codes = np.where(np.max(turn, axis=-1) > math.radians(JUMP_DEG), _SEAM, codes)
        codes = np.where(np.asarray(answers.ok), codes, _UNSERVED)
        return V, codes, points

    def _word(self, code: int, q11: np.ndarray) -> str:
        """What a limiter code (or `_SEAM`, `_UNSERVED`) means for the jog."""
        if code == _UNSERVED:
            return "the edge of what the table serves"
        if code == _SEAM:
            return (
                f"a seam of the table just ahead of {_point(self.reference_ft)}: the arm "
                "would switch shape there, so the jog stops in front of it (go round it)"
            )
        word = _WORDS.get(CHECK_WORDS[code], CHECK_WORDS[code])
        if code in (6, 7):
            c = clearance_of(self.ik.model, np.asarray(q11)[_EXPAND])
            surface = surface_name(self.ik.model.tank, int(c.tank_surface))
            link = LINK_NAMES[int(c.tank_link)]
            return f"{word} ({link} {float(c.tank_ft):.2f} ft from the {surface})"
        return word


def _point(p: np.ndarray) -> str:
    return f"({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) ft"
