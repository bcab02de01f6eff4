"""The one exception hierarchy of `emma`.

Every error raised on purpose by `emma` is an `EmmaError`; its message says what was wrong
and what is allowed. The classes that describe bad input also derive from `ValueError`, so
callers that only know the standard library still catch them.
"""

from __future__ import annotations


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
