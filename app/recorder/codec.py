"""A controller state as JSON and back, exactly.

The recording's `/emma/state` channel carries every published `ControllerState` as a JSON
object (what Foxglove's Raw Messages and Plot panels read without set-up): arrays as
(nested) lists of numbers, tuples as lists, the task and the drives' report as objects.
`state_from_json` rebuilds the very state, bit for bit: Python writes a float as the
shortest text that reads back to the same float, and the dataclasses' own field types say
which lists were arrays (float64) and which were tuples. Never pickle: a recording is a
file that travels, and reading one must not run its code.

    text = state_json(state)          # str, one line
    state_from_json(text) == state    # field by field (arrays equal, same dtype)
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from functools import cache
from typing import Any, TypeVar, Union

import numpy as np

from emma.control.state import ControllerState

T = TypeVar("T")


def state_json(state: ControllerState) -> str:
    """`state` as one line of JSON (non-finite numbers as null: JSON has none)."""
    return json.dumps(_plain(state), separators=(",", ":"), allow_nan=False)


def state_from_json(text: str | bytes) -> ControllerState:
    """The state `state_json` wrote; ValueError if `text` is not one."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"not a recorded state: {error}") from None
    return _build(ControllerState, data)


def _plain(value: Any) -> Any:
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f" and np.isfinite(value).all():
            return value.tolist()  # Python floats: the same as one by one, at once
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        number = float(value)
        return number if math.isfinite(number) else None
    names = _field_names(value.__class__)
    if names is not None:
        return {name: _plain(getattr(value, name)) for name in names}
    return value


@cache
def _field_names(cls: type) -> tuple[str, ...] | None:
    """A dataclass's field names, or None for another type."""
    if not dataclasses.is_dataclass(cls):
        return None
    return tuple(f.name for f in dataclasses.fields(cls))


@cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _build(cls: type[T], data: Any) -> T:
    if not isinstance(data, dict):
        raise ValueError(f"a recorded {cls.__name__} must be an object, not {data!r:.60}")
    hints = _hints(cls)  # type: ignore[arg-type]
    values = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        if f.name in data:
            values[f.name] = _value(hints[f.name], data[f.name])
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ValueError(f"a recorded {cls.__name__} has no {f.name!r}")
    return cls(**values)


def _value(kind: Any, data: Any) -> Any:
    origin = typing.get_origin(kind)
    if origin in (Union, types.UnionType):
        options = [k for k in typing.get_args(kind) if k is not type(None)]
        if data is None:
            return None
        kind = options[0] if len(options) == 1 else kind
        origin = typing.get_origin(kind)
    if kind is np.ndarray:
        return np.asarray(_finite(data), dtype=float)
    if origin is tuple:
        args = typing.get_args(kind)
        inner = args[0] if len(args) == 2 and args[1] is Ellipsis else None
        if inner is None:
            return tuple(_value(a, v) for a, v in zip(args, data, strict=True))
        return tuple(_value(inner, v) for v in data)
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):
        return _build(kind, data)
    if kind is float:
        return math.nan if data is None else float(data)
    return data


def _finite(data: Any) -> Any:
    """Nulls (what JSON writes for NaN) back to NaN inside nested lists."""
    if isinstance(data, list):
        return [_finite(v) for v in data]
    return math.nan if data is None else data


__all__ = ["state_from_json", "state_json"]
