"""EMMA: the robot, its kinematics, clearance and IK tables. Knows nothing of the web."""

from emma.arm.clearance import Clearance
from emma.arm.model import Model, default_model
from emma.arm.spec import INDEPENDENT_JOINT_NAMES, JOINT_NAMES, LINK_NAMES, ArmConfig, JointSpec
from emma.arm.tank import Box, Cylinder, TankConfig, WasteSurface
from emma.control.clock import FakeClock, RealClock
from emma.control.controller import (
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
from emma.ik.table_ik import IKResult, TableIK
from emma.tables.table import Table, load_table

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
