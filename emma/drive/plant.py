"""The simulated plant: joint servos that follow the commanded angles with a small lag.

Each of the 20 servos is a first-order lag of time constant `lag_s`, discretised exactly
for the tick: `q_measured += alpha * (q_command - q_measured)`, `alpha = 1 - exp(-dt / lag_s)`.
A measured angle is then a weighted mean of past commands, so it stays inside the joint
limits, its speed and acceleration never exceed those of the commands, and coupled joints
(equal commands) stay equal. `stall` freezes a joint, as a jammed drive would, so tests can
provoke a following-error fault.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from emma.arm.spec import JOINT_NAMES, N_JOINTS
from emma.errors import ConfigurationError
from emma.validate import as_angles


class Plant(Protocol):
    """What the controller needs of the arm's drives (simulated or real)."""

    def reset(self, q: np.ndarray) -> None:
        """Place the arm at `q` `(20,)` (rad), at rest."""
        ...

    def update(self, q_command: np.ndarray, dt: float) -> np.ndarray:
        """Send the commanded angles `(20,)` for one tick of `dt` s; return measured `(20,)`."""
        ...


class SimulatedPlant:
    """Servos with a first-order lag of `lag_s` seconds (default 0.05 s)."""

    def __init__(self, q: np.ndarray, *, lag_s: float = 0.05) -> None:
        if not (math.isfinite(lag_s) and lag_s >= 0):
            raise ConfigurationError(f"lag_s must be a finite number >= 0 s; got {lag_s}")
        self.lag_s = float(lag_s)
        self._q = as_angles(q, (N_JOINTS,)).astype(float).copy()
        self._stalled = np.zeros(N_JOINTS, dtype=bool)

    @property
    def q(self) -> np.ndarray:
        """The measured angles `(20,)` (rad), a copy."""
        return self._q.copy()

    def reset(self, q: np.ndarray) -> None:
        self._q = as_angles(q, (N_JOINTS,)).astype(float).copy()

    def update(self, q_command: np.ndarray, dt: float) -> np.ndarray:
        alpha = 1.0 if self.lag_s == 0 else -math.expm1(-dt / self.lag_s)
        moved = self._q + alpha * (q_command - self._q)
        self._q = np.where(self._stalled, self._q, moved)
        return self._q.copy()

    def stall(self, joint: int | str) -> None:
        """Freeze one joint (index 0-19 or name) where it is, like a jammed drive."""
        index = JOINT_NAMES.index(joint) if isinstance(joint, str) else int(joint)
        self._stalled[index] = True

    def release(self) -> None:
        """Let every stalled joint follow its command again."""
        self._stalled[:] = False
