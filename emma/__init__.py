"""EMMA: the robot, its kinematics, clearance and IK tables. Knows nothing of the web."""

from emma.clearance import Clearance
from emma.clock import FakeClock, RealClock
from emma.controller import (
    CommandError,
    ControlHeldError,
    Controller,
    ControllerSettings,
    ControllerState,
    ModeError,
    OutOfWorkspaceError,
)
from emma.errors import (
    CancelledError,
    ClearanceError,
    ConfigurationError,
    CouplingError,
    EmmaError,
    JointLimitError,
    ModelMismatchError,
    NonFiniteError,
    ShapeError,
    TableError,
)
from emma.ik import IKResult, TableIK
from emma.model import (
    INDEPENDENT_JOINT_NAMES,
    JOINT_NAMES,
    LINK_NAMES,
    ArmConfig,
    Box,
    Cylinder,
    JointSpec,
    Model,
    TankConfig,
    WasteSurface,
    default_model,
)
from emma.table import Table, load_table

__all__ = [
    "INDEPENDENT_JOINT_NAMES",
    "JOINT_NAMES",
    "LINK_NAMES",
    "ArmConfig",
    "Box",
    "CancelledError",
    "Clearance",
    "ClearanceError",
    "CommandError",
    "ConfigurationError",
    "ControlHeldError",
    "Controller",
    "ControllerSettings",
    "ControllerState",
    "CouplingError",
    "Cylinder",
    "EmmaError",
    "FakeClock",
    "IKResult",
    "JointLimitError",
    "JointSpec",
    "ModeError",
    "Model",
    "ModelMismatchError",
    "NonFiniteError",
    "OutOfWorkspaceError",
    "RealClock",
    "ShapeError",
    "Table",
    "TableError",
    "TableIK",
    "TankConfig",
    "WasteSurface",
    "default_model",
    "load_table",
]
