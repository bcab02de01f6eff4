"""The controller: the 50 Hz loop that drives the arm, its modes and its stops.

- `controller`: `Controller`, teleop and robotic modes, the e-stop and faults, the
  watchdogs (stale jog, operator heartbeat), tick health and the published state.
- `plant`: the arm's drives (`SimulatedPlant` here); `clock`: real or fake time;
  `mailbox`: commands handed to the tick.
- `warmup`: compiles every kernel before the first tick.

Start reading at `Controller.step` (one tick).
"""

from emma.control.clock import FakeClock, RealClock
from emma.control.controller import Controller, ControllerSettings, ControllerState
from emma.control.plant import Plant, SimulatedPlant

__all__ = [
    "Controller",
    "ControllerSettings",
    "ControllerState",
    "FakeClock",
    "Plant",
    "RealClock",
    "SimulatedPlant",
]
