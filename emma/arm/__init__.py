"""The arm in its tank: what it is, where it is, and whether a configuration is legal.

- `spec`: the 20 joints, their names, coupling and limits, the links (`ArmConfig`).
- `tank`: the tank's shell and its contents, objects and the waste surface (`TankConfig`).
- `model`: `Model`, the arm in its tank, frozen and hashed; its methods call down into
- `kinematics`: forward kinematics, chain points, the TCP and its Jacobian, and
- `clearance`: the capsules' distance from the tank, its contents and each other.
- `symmetry` (the mast rotation and the mirror), `urdf` (the arm as a URDF);
  `_kernels` and `_world_kernels` are the compiled loops under kinematics and clearance.

Start reading at `spec` and `model`, then `kinematics.chain_points`.
"""

from emma.arm.clearance import Clearance
from emma.arm.model import Model, default_model
from emma.arm.spec import ArmConfig, JointSpec
from emma.arm.tank import Box, Cylinder, TankConfig, WasteSurface

__all__ = [
    "ArmConfig",
    "Box",
    "Clearance",
    "Cylinder",
    "JointSpec",
    "Model",
    "TankConfig",
    "WasteSurface",
    "default_model",
]
