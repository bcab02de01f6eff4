"""Input checks shared by every public function: shape and finiteness, with clear messages."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from emma.arm import _kernels
from emma.errors import NonFiniteError, ShapeError

_FLOAT64 = np.dtype(np.float64)


def _all_finite(array: np.ndarray) -> bool:
    if _kernels.AVAILABLE and array.size < 4096:
        # np.isfinite(...).all() costs ~3 us on a 20-vector; the compiled loop ~0.3 us.
        return bool(_kernels.all_finite(array.reshape(-1)))
    return bool(np.isfinite(array).all())


def as_array(values: object, last: Sequence[int], name: str) -> np.ndarray:
    """`values` as a float64 array whose last axis is one of `last`; finite everywhere.

    Raises `ShapeError` or `NonFiniteError` with the offending name and the allowed shapes.
    """
    if type(values) is np.ndarray and values.dtype is _FLOAT64:
        array = values  # the common case, on every scalar call: skip the conversion
    else:
        try:
            array = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ShapeError(f"{name} must be an array of numbers: {error}") from None
    if array.ndim == 0 or array.shape[-1] not in last:
        allowed = " or ".join(f"(..., {n})" for n in last)
        raise ShapeError(f"{name} must have shape {allowed}; got {array.shape}")
    if not _all_finite(array):
        raise NonFiniteError(
            f"{name} holds NaN or infinite values; only finite numbers are allowed"
        )
    return array


def as_angles(values: object, last: Sequence[int], name: str = "q") -> np.ndarray:
    """Joint angles in radians: `as_array` with the angle wording."""
    return as_array(values, last, name)


def as_points(values: object, name: str = "points") -> np.ndarray:
    """Points `(..., 3)` in feet."""
    return as_array(values, (3,), name)
