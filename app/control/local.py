"""The controller in a thread of the station's own process, on any clock.

The station's tests use it with a `FakeClock` and step it (`run_for`, `run_ticks`), so
the web tier's rules are tested without a machine's timing; `emma serve` never does (it
runs `ProcessController`). Everything else is `emma.control.controller.Controller` itself.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from app.control.port import ControllerHealth
from emma.control.controller import Controller, ControllerState

if TYPE_CHECKING:
    from app.tables import ActiveTable
    from emma.arm.model import Model


class ThreadController(Controller):
    """`Controller` with the rest of `ControllerPort`: ready at once, tables by entry."""

    def health(self) -> ControllerHealth:
        return ControllerHealth(
            status="running",
            backend="thread",
            pid=os.getpid(),
            restarts=0,
            last_loss=None,
            warm_up_s=None,
        )

    def wait_ready(self, timeout_s: float) -> bool:
        return True

    def set_table(self, active: ActiveTable) -> int:
        return self.set_ik(active.ik)

    def set_world(self, model: Model, active: ActiveTable | None, why_none: str | None) -> int:
        return self.set_model(model, None if active is None else active.ik, why_none=why_none)

    def wait_state(
        self,
        after_tick: int,
        *,
        timeout_s: float,
        until: Callable[[ControllerState], bool] | None = None,
    ) -> ControllerState:
        """The first state after `after_tick` (and passing `until`); while the loop thread
        does not run (a test steps the clock), the latest state at once."""
        state = self.state
        deadline = time.monotonic() + timeout_s
        while self.running and time.monotonic() < deadline:
            if state.tick > after_tick and (until is None or until(state)):
                break
            time.sleep(0.002)
            state = self.state
        return state


__all__ = ["ThreadController"]
