"""The arm's drives: what the controller sends them each tick and what comes back.

- `link`: `Setpoint`, `Feedback`, the status bits and fault codes, and `Drive` (what the
  controller needs of the drives).
- `plant`: `SimulatedPlant`, the servos as first-order lags; `sim`: `SimDrive`, the
  default drive, the plant in the controller's own process.
- `dynamics`: `DriveController`, the drive controller that `emma drive-sim` serves over
  OPC UA (the plant, plus speed saturation, encoders, a watchdog, brakes and faults).
- `watch`: `DriveWatch`, every tick's feedback checked (a lost link, a sequence gap, a
  fault word, a following error, an angle outside its limits, a broken coupling).

The OPC UA link itself (client, server, node set) is in `app.drive`: `emma` has no network.
Start reading at `link`, then `watch.DriveWatch.check`.
"""

from emma.drive.link import Drive, FaultCode, Feedback, Setpoint, Status
from emma.drive.plant import Plant, SimulatedPlant
from emma.drive.sim import SimDrive
from emma.drive.watch import LINK_LOST, DriveProblem, DriveWatch, WatchSettings

__all__ = [
    "LINK_LOST",
    "Drive",
    "DriveProblem",
    "DriveWatch",
    "FaultCode",
    "Feedback",
    "Plant",
    "Setpoint",
    "SimDrive",
    "SimulatedPlant",
    "Status",
    "WatchSettings",
]
