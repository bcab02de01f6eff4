"""Robotic mode's commands (`Robotic`, a part of `emma.control.controller.Controller`):
targets and sweeps planned off the lock, and the task's pause, resume and cancel.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

import numpy as np

from emma.errors import (
    CancelledCommandError,
    CommandError,
    EmmaError,
    ModeError,
    NonFiniteError,
    StalePlanError,
)
from emma.motion.follower import PathFollower
from emma.motion.planning import Speeds, TaskPlan, TaskState

if TYPE_CHECKING:
    pass

from emma.control.base import ControllerBase
from emma.control.state import ServoAnswer, ServoState, _point, _read_only
from emma.motion.servo import ServoJog, parse_twist


class Robotic(ControllerBase):
    """Robotic mode's commands (a part of `Controller`): a target or a sweep planned off the
    lock and installed unless it went stale meanwhile; pause, resume and cancel a task."""

    def set_target(
        self,
        target_ft: object,
        *,
        client_id: str | None = None,
        cancelled: Callable[[], bool] | None = None,
    ) -> int:
        """Robotic target point (ft, world). Plans a path from the commanded state (no jump)
        and follows it. Out of the workspace: `OutOfWorkspaceError` with the nearest
        reachable point, and the arm goes on as before.

        The IK and the plan run here, on the caller's thread, with no lock held: the tick
        and the e-stop never wait for them. The plan is installed only if nothing made it
        stale meanwhile (an e-stop, any stop, a mode change, a reset, a newer target):
        otherwise `StalePlanError`, and the arm goes on with what it was doing. cancelled:
        asked (under the lock) just before the plan is installed; True drops it
        (`CancelledCommandError`: its sender stopped waiting).
        """
        try:
            target = np.array(target_ft, dtype=float).reshape(-1)
        except (TypeError, ValueError) as error:
            raise CommandError(f"target must be 3 numbers (x, y, z ft): {error}") from None
        with self._lock:
            self._require_control(client_id)
            self._require_mode("robotic", "a robotic target")
            if target.shape != (3,):
                raise self._reject(f"target must be 3 numbers (x, y, z ft); got {target.size}")
            if not np.all(np.isfinite(target)):
                raise self._reject(
                    "target holds NaN or infinite values: rejected, nothing moved",
                    NonFiniteError,
                )
            if self._ik is None:
                why = self._no_ik or "none is active"
                raise self._reject(f"robotic targets need an IK table; {why}", ModeError)
            # A newer target makes every plan still in progress stale.
            self._epoch += 1
            epoch, ik = self._epoch, self._ik
            q11, dq11 = self._q11.copy(), self._dq11.copy()
        with self._rejecting(), self._planning_of(epoch, f"target {_point(target)}"):
            follower, answer_error = self._planning.plan(
                "target", ik, self._limiter, self.model, target, q11, dq11, self._speeds()
            )[:2]
            return self._install(follower, target, answer_error, epoch, None, cancelled)

    def _install(
        self,
        follower: PathFollower,
        target: np.ndarray,
        answer_error: float,
        epoch: int,
        task: TaskState | None,
        cancelled: Callable[[], bool] | None = None,
    ) -> int:
        """Follow a plan made off the lock, unless something made it stale meanwhile or
        its sender stopped waiting for it (`cancelled`)."""
        with self._lock:
            what = "target" if task is None else f"{task.kind} starting at"
            if cancelled is not None and cancelled():
                self._rejected = (
                    f"{what} {_point(target)} cancelled: its sender stopped waiting; "
                    "nothing moved for it"
                )
                raise CancelledCommandError(self._rejected)
            if self._epoch != epoch:
                raise StalePlanError(
                    f"{what} {_point(target)} dropped: a stop, a mode change or a newer "
                    "command came in while its path was planned; nothing moved for it"
                )
            replaced = (
                "replaced by a new target" if task is None else f"replaced by a new {task.kind}"
            )
            self._end_task(replaced)
            self._end_servo(replaced)
            self._epoch += 1
            self._follower = follower
            self._target_ft = target
            self._ik_error_ft = answer_error
            self._rejected = None
            self._task, self._task_cancel = task, False
            return self._tick

    # ------------------------------------------------------------------ servo jogging

    def servo(
        self,
        linear_ft_s: object,
        *,
        frame: str = "tank",
        gripper_rad_s: float = 0.0,
        client_id: str | None = None,
    ) -> ServoAnswer:
        """Servo jog (robotic mode): push the TCP at `linear_ft_s` (3,) ft/s in `frame`
        ("tank": x, y, z; "tool": the gripper's axes as the jog began; "cylindrical":
        radial, around the mast, vertical) and open the jaws at `gripper_rad_s`.

        The command holds for `servo_timeout_s` (0.2 s): refresh it to keep moving; let go
        (zeros) or stop refreshing and the TCP decelerates to rest. Each tick the table IK
        gives the joints (`emma.motion.servo.ServoJog`), under every limit; the TCP speed is
        capped at the robotic TCP speed limit times the speed scale. A jog replaces a
        robotic target or task. Bad values: `CommandError`, nothing moves. Returns the tick
        after which it holds and the jog's number (`ServoState.jog`; 0: a let-go with no
        jog running, which does nothing).
        """
        try:
            twist = parse_twist(linear_ft_s, frame, gripper_rad_s)
        except CommandError as error:
            raise self._reject(str(error)) from None
        with self._lock:
            self._require_control(client_id)
            self._require_mode("robotic", "a servo jog")
            if self._ik is None:
                why = self._no_ik or "none is active"
                raise self._reject(f"servo jogging needs an IK table; {why}", ModeError)
            now = self._clock.now()
            if self._servo is None:
                if not (np.any(twist.linear_ft_s) or twist.gripper_rad_s):
                    return ServoAnswer(self._tick, 0)  # letting go with no jog: nothing to do
                settings = self.settings
                try:
                    jog = ServoJog(
                        self._ik,
                        self._limiter,
                        self._q11,
                        self._dq11,
                        now,
                        speed_ft_s=settings.tcp_speed_ft_s,
                        acceleration_ft_s2=settings.servo_acceleration_ft_s2,
                        timeout_s=settings.servo_timeout_s,
                    )
                except CommandError as error:
                    raise self._reject(str(error)) from None
                self._end_task("replaced by a servo jog")
                self._epoch += 1  # a plan in progress is stale now
                self._follower = None
                self._target_ft = None
                self._ik_error_ft = None
                self._jogs += 1
                self._servo = jog
                start = _read_only(jog.reference_ft)
                self._servo_state = ServoState(
                    jog=self._jogs,
                    frame=twist.frame,
                    commanded_ft_s=_read_only(np.zeros(3)),
                    velocity_ft_s=_read_only(jog.velocity_ft_s),
                    gripper_rad_s=0.0,
                    start_ft=start,
                    tcp_ft=start,
                    travelled_ft=0.0,
                    messages=0,
                    held=None,
                    ended=None,
                    started_s=now,
                    ended_s=None,
                )
            self._servo.command(twist, now)
            self._rejected = None
            return ServoAnswer(self._tick, self._jogs)

    # ------------------------------------------------------------------ tasks

    def start_sweep(
        self,
        points_ft: object,
        *,
        client_id: str | None = None,
        cancelled: Callable[[], bool] | None = None,
    ) -> int:
        """Run a sweep (robotic mode): a path planned from the commanded state to the
        first of `points_ft` `(N, 3)` ft, then along the points (straight between them,
        configurations from the table IK) under every limit, at the TCP speed limit times
        the speed scale. Planned like `set_target` (no lock held; `StalePlanError` if
        something made it stale); a point the table cannot serve refuses the whole sweep
        (`CommandError`), and nothing moves."""
        try:
            points = np.array(points_ft, dtype=float)
        except (TypeError, ValueError) as error:
            raise CommandError(f"a sweep is (N, 3) points (x, y, z ft): {error}") from None
        with self._lock:
            self._require_control(client_id)
            self._require_mode("robotic", "a sweep")
            if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
                raise self._reject(f"a sweep is 2 or more points (x, y, z ft); got {points.shape}")
            if not np.all(np.isfinite(points)):
                raise self._reject("a sweep with NaN or infinite points: rejected", NonFiniteError)
            if self._ik is None:
                why = self._no_ik or "none is active"
                raise self._reject(f"a sweep needs an IK table; {why}", ModeError)
            self._epoch += 1
            epoch, ik = self._epoch, self._ik
            q11, dq11 = self._q11.copy(), self._dq11.copy()
        with self._rejecting(), self._planning_of(epoch, f"sweep of {len(points)} points"):
            plan = self._planning.plan(
                "sweep", ik, self._limiter, self.model, points, q11, dq11, self._speeds()
            )
            assert isinstance(plan, TaskPlan)
            follower, answer_error, task, end = plan
            return self._install(follower, end, answer_error, epoch, task, cancelled)

    def _require_task(self, client_id: str | None, action: str) -> PathFollower:
        self._require_control(client_id)
        task, follower = self._task, self._follower
        if task is None or not task.active or follower is None:
            raise self._reject(f"{action}: no task is running", ModeError)
        return follower

    def pause_task(self, *, client_id: str | None = None) -> int:
        """Pause the running task: the arm slows down along its path and rests on it."""
        with self._lock:
            self._require_task(client_id, "pause").pause()
            return self._tick

    def resume_task(self, *, client_id: str | None = None) -> int:
        """Go on with a paused task from where it rests (refused under an e-stop)."""
        with self._lock:
            follower = self._require_task(client_id, "resume")
            self._require_unlatched("resuming a task")
            if self._task_cancel:
                raise self._reject("resume: the task is being cancelled", ModeError)
            follower.resume()
            return self._tick

    def cancel_task(self, *, client_id: str | None = None) -> int:
        """Stop the running task: the arm slows down along its path, rests on it, and
        robotic mode holds there."""
        with self._lock:
            self._require_task(client_id, "cancel").pause()
            self._task_cancel = True
            return self._tick

    def _speeds(self) -> Speeds:
        return Speeds(self.settings.tcp_speed_ft_s, self.settings.tcp_acceleration_ft_s2)

    @contextlib.contextmanager
    def _planning_of(self, epoch: int, what: str) -> Iterator[None]:
        """While the plan of `epoch` is made and installed, the state says so (and the arm
        is not at rest); a newer plan takes the words over."""
        with self._lock:
            self._planning_what, self._planning_epoch = what, epoch
        try:
            yield
        finally:
            with self._lock:
                if self._planning_epoch == epoch:
                    self._planning_what = None

    @contextlib.contextmanager
    def _rejecting(self) -> Iterator[None]:
        """A plan refused says why in `state.rejected` (its own words, or the planner's)."""
        try:
            yield
        except EmmaError as error:
            self._rejected = getattr(error, "rejected", None) or str(error)
            raise
