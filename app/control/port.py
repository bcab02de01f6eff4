"""What the web tier may ask of a controller, wherever the controller runs.

`ControllerPort` is the whole surface the UI, the API and the station use: the state,
subscriptions, the operator rule, the commands, the e-stop, the table, health and
life cycle. Two implementations: `ProcessController` (`emma serve`: the loop in its own
process) and `ThreadController` (the loop in a thread of this process, on any clock: the
tests that step a `FakeClock`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol

if TYPE_CHECKING:
    from app.tables import ActiveTable
    from emma.arm.model import Model
    from emma.control.controller import ControllerSettings, ControllerState, TickTiming
    from emma.control.state import ServoAnswer

ControllerStatus = Literal["not started", "starting", "running", "lost", "restarting", "stopped"]


@dataclass(frozen=True)
class ControllerHealth:
    """How the controller is, for `/health` and the UI.

    status: "starting" (compiling kernels), "running", "lost" (the process died or hung;
    a restart follows), "restarting", "stopped", "not started". backend: "process" or
    "thread". pid: the controller's process. restarts: since the station started.
    last_loss: what happened at the last loss, or None. warm_up_s: kernel compile or load
    time of the running controller. error: why it could not start, or None. priority:
    how the tick thread is scheduled ("SCHED_FIFO 10", "nice -10", "normal ...").
    """

    status: ControllerStatus
    backend: Literal["process", "thread"]
    pid: int | None
    restarts: int
    last_loss: str | None
    warm_up_s: float | None
    error: str | None = None
    priority: str | None = None


class ControllerPort(Protocol):
    """The controller as the web tier sees it (see `emma.control.controller.Controller`)."""

    @property
    def settings(self) -> ControllerSettings: ...

    @property
    def state(self) -> ControllerState: ...

    @property
    def operator(self) -> str | None: ...

    @property
    def running(self) -> bool: ...

    def health(self) -> ControllerHealth: ...

    def timing(self, since_tick: int = 0) -> TickTiming: ...

    def start(self) -> None: ...

    def stop(self, timeout_s: float = 2.0) -> None: ...

    def wait_ready(self, timeout_s: float) -> bool: ...

    def subscribe(self, callback: Callable[[ControllerState], object]) -> Callable[[], None]: ...

    def wait_state(
        self,
        after_tick: int,
        *,
        timeout_s: float,
        until: Callable[[ControllerState], bool] | None = None,
    ) -> ControllerState: ...

    def claim_operator(self, client_id: str) -> bool: ...

    def release_operator(self, client_id: str) -> int: ...

    def operator_heartbeat(self, client_id: str) -> int: ...

    def operator_disconnected(self, client_id: str, reason: str | None = None) -> int: ...

    def set_mode(self, mode: str, *, client_id: str | None = None) -> int: ...

    def set_target(self, target_ft: object, *, client_id: str | None = None) -> int: ...

    def set_joint_targets(self, q11: object, *, client_id: str | None = None) -> int: ...

    def jog(self, dq11: object, *, client_id: str | None = None) -> int: ...

    def servo(
        self,
        linear_ft_s: object,
        *,
        frame: str = "tank",
        gripper_rad_s: float = 0.0,
        client_id: str | None = None,
    ) -> ServoAnswer: ...

    def set_speed_scale(self, scale: float, *, client_id: str | None = None) -> int: ...

    def estop(self, reason: str = "operator", *, client_id: str | None = None) -> int: ...

    def reset(self, *, client_id: str | None = None) -> int: ...

    def start_sweep(self, points_ft: object, *, client_id: str | None = None) -> int: ...

    def pause_task(self, *, client_id: str | None = None) -> int: ...

    def resume_task(self, *, client_id: str | None = None) -> int: ...

    def cancel_task(self, *, client_id: str | None = None) -> int: ...

    def set_table(self, active: ActiveTable) -> int: ...

    def set_world(self, model: Model, active: ActiveTable | None, why_none: str | None) -> int:
        """Run `model`'s contents with `active`'s table, or with no IK (robotic targets
        refused, saying `why_none`); only when stopped at rest (`Controller.set_model`)."""
        ...


__all__ = ["ControllerHealth", "ControllerPort", "ControllerStatus"]
