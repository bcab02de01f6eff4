"""The `sim` drive: the simulated plant in the controller's own process (the default).

Each exchange moves the plant one tick under the setpoint and reports at once, so the
feedback always acknowledges the setpoint just sent: the controller behaves exactly as it
did before drives had a link of their own.
"""

from __future__ import annotations

import numpy as np

from emma.arm.spec import N_JOINTS
from emma.drive.link import Feedback, Setpoint, Status
from emma.drive.plant import Plant

_ENABLED = np.full(N_JOINTS, int(Status.ENABLED), dtype=np.uint16)
_NO_FAULT = np.zeros(N_JOINTS, dtype=np.uint16)


class SimDrive:
    """A `Drive` over a `Plant` (default: the controller's `SimulatedPlant`)."""

    kind = "sim"

    def __init__(self, plant: Plant) -> None:
        self.plant = plant
        self._q: np.ndarray | None = None
        self._counter = 0
        self._clock_s = 0.0

    def reset(self, q: np.ndarray) -> None:
        self.plant.reset(q)
        self._q = np.asarray(q, dtype=float).copy()

    def exchange(self, setpoint: Setpoint, dt: float) -> Feedback:
        previous = self._q
        q = np.asarray(self.plant.update(setpoint.q, dt), dtype=float)
        dq = np.zeros(N_JOINTS) if previous is None else (q - previous) / dt
        self._q = q
        self._counter += 1
        self._clock_s += dt
        return Feedback(
            q=q,
            dq=dq,
            status=_ENABLED,
            fault=_NO_FAULT,
            counter=self._counter,
            clock_s=self._clock_s,
            seq_echo=setpoint.seq,
            gaps=0,
            enabled=True,
            brakes=False,
            stopped_why="",
        )

    def link(self) -> str | None:
        return None

    def close(self) -> None:
        pass
