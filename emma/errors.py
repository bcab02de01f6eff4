"""The one exception hierarchy of `emma`.

Every error raised on purpose by `emma` is an `EmmaError`; its message says what was wrong
and what is allowed. The classes that describe bad input also derive from `ValueError`, so
callers that only know the standard library still catch them.
"""

from __future__ import annotations

import numpy as np


class EmmaError(Exception):
    """Base of every error that `emma` raises on purpose."""


class ShapeError(EmmaError, ValueError):
    """An array has the wrong shape (for example `q` whose last axis is not 20)."""


class NonFiniteError(EmmaError, ValueError):
    """An input holds NaN or infinity."""


class JointLimitError(EmmaError, ValueError):
    """A joint angle is outside its limits where a legal configuration is required."""


class CouplingError(EmmaError, ValueError):
    """A 20-vector does not obey the stage coupling (equal bends, shared jaw opening)."""


class ClearanceError(EmmaError, ValueError):
    """A configuration violates tank or self clearance where a legal one is required."""


class ConfigurationError(EmmaError, ValueError):
    """A model, grid, profile or trainer setting is inconsistent or out of range."""


class TableError(EmmaError):
    """A table file cannot be used: corrupt, truncated, wrong format or foreign model."""


class ModelMismatchError(TableError):
    """A table was trained for another robot or tank model than the running one."""


class CancelledError(EmmaError):
    """A long computation (training) was cancelled by its caller."""


# ---------------------------------------------------------------------- the controller's


class ControlHeldError(EmmaError):
    """A motion command while a browser operator holds control and the command is not theirs
    (the API answers 409)."""


class ModeError(EmmaError):
    """A command that the present mode or stop does not allow, for example a joint target
    outside teleop or a mode change while the e-stop is latched (the API answers 409)."""


class DriveLinkError(ModeError):
    """Motion refused because the link to the drives is lost, or was lost and not yet reset
    (the API answers 503 with the reason)."""


class StalePlanError(ModeError):
    """A robotic target whose plan was overtaken while it was computed (an e-stop, a stop, a
    mode change or a newer target came in): the plan is dropped and nothing moves for it."""


class CancelledCommandError(StalePlanError):
    """A command cancelled before it took effect (its sender stopped waiting for it):
    nothing moved for it."""


class WorldFileError(EmmaError, ValueError):
    """A world file (or world data) that cannot be used; the message says where and why."""


class CommandError(EmmaError, ValueError):
    """A command with a value outside what is allowed (the API answers 422)."""


class OutOfWorkspaceError(CommandError):
    """A robotic target the table IK cannot serve within its tolerance; nothing moves.

    reason: "out of workspace" (outside the reached cells), another `emma.ik.table_ik` reason
    (e.g. "error above tolerance"), "path error above tolerance" (the path to it
    passes where the IK is off by more than the tolerance) or "no way round the contents"
    (every path found brings the arm too near an object or the waste). nearest_ft: (3,) the nearest
    reachable point (the target itself when the reason is not "out of workspace").
    """

    def __init__(self, message: str, *, nearest_ft: np.ndarray, reason: str) -> None:
        super().__init__(message)
        self.nearest_ft = np.asarray(nearest_ft, dtype=float).copy()
        self.reason = reason

    def __reduce__(self) -> tuple[object, ...]:
        # Keyword-only fields: pickled by hand, so the error crosses a process boundary.
        return (_out_of_workspace, (str(self), self.nearest_ft, self.reason))


def _out_of_workspace(message: str, nearest_ft: np.ndarray, reason: str) -> OutOfWorkspaceError:
    return OutOfWorkspaceError(message, nearest_ft=nearest_ft, reason=reason)
