"""The controller: the 50 Hz loop that drives the arm, its modes and its stops.

- `controller`: `Controller`, the loop, the operator rule, teleop, the stops' commands;
  its parts: `robotic` (targets, sweeps, tasks), `tick` (one tick), `base` (the state and
  the checks every command makes), `stops` (the e-stop latch and faults), `watchdogs`
  (stale jog, operator heartbeat, the link) and `health` (late and missed ticks);
  `state`: the settings and the published state.
- `plant`: the arm's drives (`SimulatedPlant` here); `clock`: real or fake time;
  `mailbox`: commands handed to the tick.
- `warmup`: compiles every kernel before the first tick.

Start reading at the `controller` docstring, then `tick.Ticking.step` (one tick).
"""

from emma.control.clock import FakeClock, RealClock
from emma.control.controller import Controller, ControllerSettings, ControllerState
from emma.drive.plant import Plant, SimulatedPlant

__all__ = [
    "Controller",
    "ControllerSettings",
    "ControllerState",
    "FakeClock",
    "Plant",
    "RealClock",
    "SimulatedPlant",
]
