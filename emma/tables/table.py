"""IK tables: the trained configuration of every grid node, and their file format.

A table file is one self-describing zip (``.npz``): one ``.npy`` member per array and a
``meta.json`` member with the metadata (robot and tank configuration and its hash, grid,
constraint profile, trainer settings, seed, duration, FK evaluations, format version and a
SHA-256 of the arrays). `numpy.load` reads it; `load_table` checks it. Writes go to a
temporary file in the same folder, then are renamed over the target (atomic on POSIX).
"""

from __future__ import annotations

import enum
import hashlib
import io
import json
import math
import os
import tempfile
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from emma.errors import ConfigurationError, ModelMismatchError, ShapeError, TableError
from emma.tables.grid import AXIS_NAMES, Grid
from emma.arm.spec import INDEPENDENT_OF_JOINT, N_POSITIONING
from emma.arm.tank import contents_hash
from emma.arm.model import default_model

if TYPE_CHECKING:
    from emma.arm.model import Model

FORMAT = "emma-ik-table"
FORMAT_VERSION = 1
SUFFIX = ".npz"
META_MEMBER = "meta.json"
TABLE_FILE_MODE = 0o644


class Reason(enum.IntEnum):
    """Why a node is (not) reached; stored per node as int8."""

    REACHED = 0
    OUTSIDE_TANK = 1
    OUT_OF_REACH = 2
    TANK_CLEARANCE = 3
    SELF_CLEARANCE = 4
    JOINT_LIMITS = 5
    PROFILE = 6

    @property
    def label(self) -> str:
        """Words for people: "reached", "out of reach", "tank clearance", ..."""
        return REASON_LABELS[self]


REASON_LABELS: dict[Reason, str] = {
    Reason.REACHED: "reached",
    Reason.OUTSIDE_TANK: "outside tank",
    Reason.OUT_OF_REACH: "out of reach",
    Reason.TANK_CLEARANCE: "tank clearance",
    Reason.SELF_CLEARANCE: "self clearance",
    Reason.JOINT_LIMITS: "joint limits",
    Reason.PROFILE: "profile constraint",
}


# ------------------------------------------------------------------ read-only metadata


def freeze(value: Any) -> Any:
    """Plain JSON-like data -> read-only: mappings become MappingProxyType, lists tuples."""
    if isinstance(value, Mapping):
        return MappingProxyType({str(k): freeze(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    return value


def thaw(value: Any) -> Any:
    """The inverse of `freeze`: plain dicts and lists, ready for `json.dumps`."""
    if isinstance(value, Mapping):
        return {str(k): thaw(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [thaw(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


# ------------------------------------------------------------------ the table


def _readonly_copy(values: Any, dtype: type | np.dtype, shape: tuple[int, ...], name: str) -> Any:
    array = np.array(values, dtype=dtype, copy=True)
    if array.shape != shape:
        raise ShapeError(f"table {name} must have shape {shape}; got {array.shape}")
    array.flags.writeable = False
    return array


# 20 joints from the 10 positioning joints; the gripper (independent joint 10) reads 0.
_EXPAND_10 = np.array([min(i, N_POSITIONING) for i in INDEPENDENT_OF_JOINT])


@dataclass(frozen=True, eq=False)
class Table:
    """A trained IK table (read-only).

    grid: the nodes. q10: `shape + (10,)` positioning joints per node (rad).
    reached: `shape` bool, a legal configuration within the tolerance of the node.
    error_ft: `shape` TCP distance to the node (ft; NaN outside the tank).
    penalty: `shape` sum of joint-space distances to the reached neighbours (rad).
    reason: `shape` int8 `Reason` codes. meta: read-only mapping (JSON-like).
    """

    grid: Grid
    q10: np.ndarray
    reached: np.ndarray
    error_ft: np.ndarray
    penalty: np.ndarray
    reason: np.ndarray
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        shape = self.grid.shape
        arrays = {
            "q10": (np.float64, (*shape, N_POSITIONING)),
            "reached": (np.bool_, shape),
            "error_ft": (np.float64, shape),
            "penalty": (np.float64, shape),
            "reason": (np.int8, shape),
        }
        for name, (dtype, want) in arrays.items():
            object.__setattr__(self, name, _readonly_copy(getattr(self, name), dtype, want, name))
        if not np.isfinite(self.q10).all():
            raise ConfigurationError("table q10 must be finite everywhere (use 0 for no solution)")
        codes = set(int(v) for v in np.unique(self.reason))
        unknown = codes - {int(r) for r in Reason}
        if unknown:
            raise ConfigurationError(f"table reason holds unknown codes {sorted(unknown)}")
        if bool((self.reached != (self.reason == Reason.REACHED)).any()):
            raise ConfigurationError("table reached must be exactly the nodes of reason REACHED")
        object.__setattr__(self, "meta", freeze(dict(self.meta)))

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape."""
        return self.grid.shape

    @property
    def nodes(self) -> np.ndarray:
        """Node positions `shape + (3,)` (ft) in the table's frame (see `Grid.nodes`)."""
        return self.grid.nodes

    @property
    def q(self) -> np.ndarray:
        """The 20 joint angles per node `shape + (20,)` (rad), gripper closed (0)."""
        padded = np.concatenate([self.q10, np.zeros((*self.shape, 1))], axis=-1)
        q = padded[..., _EXPAND_10]
        q.flags.writeable = False
        return q

    @property
    def model_hash(self) -> str:
        """The hash of the model the table was trained for ("" if unknown)."""
        return str(self.meta.get("model_hash", ""))

    def reason_labels(self) -> np.ndarray:
        """`shape` array of reason words ("reached", "out of reach", ...)."""
        labels = np.array([REASON_LABELS[r] for r in Reason], dtype=object)
        return labels[self.reason.astype(np.int64)]

    def stats(self) -> dict[str, Any]:
        """Summary figures for people (inches, degrees): counts, TCP error, neighbour steps."""
        reached = self.reached
        error_in = self.error_ft[reached] * 12.0
        step = neighbour_step_deg(self.grid, self.q10, reached)[reached]
        counts = {REASON_LABELS[r]: int((self.reason == r).sum()) for r in Reason}
        return {
            "n_nodes": self.grid.size,
            "n_inside": self.grid.n_inside,
            "n_reached": int(reached.sum()),
            "reasons": counts,
            "tcp_error_max_in": float(error_in.max()) if error_in.size else math.nan,
            "tcp_error_median_in": float(np.median(error_in)) if error_in.size else math.nan,
            "penalty_mean_rad": float(self.penalty[reached].mean()) if reached.any() else math.nan,
            "neighbour_step_mean_deg": float(step.mean()) if step.size else math.nan,
            "neighbour_step_max_deg": float(step.max()) if step.size else math.nan,
        }


# ------------------------------------------------------------------ neighbour measures


def _neighbour_differences(
    grid: Grid, q10: np.ndarray, active: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Joint differences to every neighbour `(size, K, 10)` and which count `(size, K)`."""
    flat = q10.reshape(grid.size, N_POSITIONING)
    table = grid.neighbour_table
    on = active.reshape(-1)
    valid = (table >= 0) & on[:, None] & on[np.maximum(table, 0)]
    difference = flat[np.maximum(table, 0)] - flat[:, None, :]
    return difference, valid


def neighbour_penalty(grid: Grid, q10: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Per node: sum of joint-space distances (rad) to its active neighbours, `grid.shape`.

    q10: `grid.shape + (10,)` (rad); active: `grid.shape` bool (typically: reached). An
    inactive node has penalty 0 and does not count as anyone's neighbour.
    """
    difference, valid = _neighbour_differences(grid, q10, active)
    distance = np.sqrt(np.einsum("nkj,nkj->nk", difference, difference))
    return np.where(valid, distance, 0.0).sum(axis=1).reshape(grid.shape)


def neighbour_step_deg(grid: Grid, q10: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Per node: largest per-joint difference (deg) to an active neighbour, mast excluded.

    `grid.shape`; 0 for a node without active neighbours.
    """
    difference, valid = _neighbour_differences(grid, q10, active)
    step = np.abs(difference[..., 1:]).max(axis=-1)
    return np.degrees(np.where(valid, step, 0.0).max(axis=1)).reshape(grid.shape)


# ------------------------------------------------------------------ metadata helpers


EMPTY_CONTENTS_HASH = contents_hash((), None)
"""The world hash of the empty tank, also that of tables older than the world model."""


def model_meta(model: Model) -> dict[str, Any]:
    """The metadata entries that tie a table to its model: configuration and hash."""
    return {
        "model_hash": model.hash,
        "model": thaw(model.to_dict()),
        "obstacles": len(model.tank.obstacles),
        "world_hash": model.tank.contents_hash,
    }


# ------------------------------------------------------------------ file format


def _arrays_of(table: Table) -> dict[str, np.ndarray]:
    arrays = {f"axis_{n}": a for n, a in zip(table.grid.axis_names, table.grid.axes, strict=True)}
    arrays.update(
        inside=table.grid.inside,
        q10=table.q10,
        reached=table.reached,
        error_ft=table.error_ft,
        penalty=table.penalty,
        reason=table.reason,
    )
    return arrays


def _expected(kind: str, shape: tuple[int, ...]) -> dict[str, tuple[np.dtype, tuple[int, ...]]]:
    """The arrays a table file of this grid must hold: name -> (dtype, shape)."""
    f8, b1 = np.dtype(np.float64), np.dtype(np.bool_)
    expected: dict[str, tuple[np.dtype, tuple[int, ...]]] = {
        f"axis_{n}": (f8, (size,)) for n, size in zip(AXIS_NAMES[kind], shape, strict=True)
    }
    expected.update(
        inside=(b1, shape),
        q10=(f8, (*shape, N_POSITIONING)),
        reached=(b1, shape),
        error_ft=(f8, shape),
        penalty=(f8, shape),
        reason=(np.dtype(np.int8), shape),
    )
    return expected


def arrays_checksum(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 (hex) over every array's name, dtype, shape and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        array = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}|{array.dtype.str}|{array.shape}|".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def table_path(path: str | os.PathLike[str]) -> Path:
    """`path` with the `.npz` suffix added when it has none."""
    p = Path(path)
    return p if p.suffix else p.with_suffix(SUFFIX)


def save_table(table: Table, path: str | os.PathLike[str]) -> Path:
    """Write `table` to `path` (`.npz` added if no suffix) atomically; returns the path.

    The file appears complete or not at all: it is written to a temporary file in the same
    folder, flushed to disk, then renamed over `path`.
    """
    if not table.model_hash:
        raise TableError("table meta has no model_hash; build it with emma.tables.table.model_meta")
    target = table_path(path)
    arrays = _arrays_of(table)
    meta = thaw(table.meta)
    meta.update(
        format=FORMAT,
        format_version=FORMAT_VERSION,
        grid=table.grid.describe(),
        checksum_sha256=arrays_checksum(arrays),
    )
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=".tmp", dir=target.parent
    )
    try:
        with os.fdopen(handle, "wb") as file:
            with zipfile.ZipFile(file, "w", compression=zipfile.ZIP_DEFLATED) as archive:
                archive.writestr(META_MEMBER, json.dumps(meta, indent=1, allow_nan=True))
                for name, array in arrays.items():
                    buffer = io.BytesIO()
                    np.lib.format.write_array(
                        buffer, np.ascontiguousarray(array), allow_pickle=False
                    )
                    archive.writestr(f"{name}.npy", buffer.getvalue())
            file.flush()
            os.fsync(file.fileno())
        # mkstemp makes the file private; a table is an ordinary readable file.
        os.chmod(temporary, TABLE_FILE_MODE)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return target


_UNREADABLE = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    NotImplementedError,  # a compression method this build lacks
    OSError,
    EOFError,
    ValueError,  # UnicodeDecodeError and numpy's format errors among them
    zlib.error,
    RecursionError,
)
"""What reading a damaged table file raises (every one becomes a `TableError`)."""


def _open(path: Path) -> zipfile.ZipFile:
    if not path.is_file():
        raise TableError(f"no table file at {path}")
    try:
        return zipfile.ZipFile(path, "r")
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, zlib.error) as error:
        raise TableError(
            f"{path} is not a readable table file (corrupt or truncated zip): {error}"
        ) from None


def _read_meta(path: Path, archive: zipfile.ZipFile) -> dict[str, Any]:
    try:
        meta = json.loads(archive.read(META_MEMBER))
    except KeyError:
        raise TableError(f"{path} is not an EMMA table: it has no {META_MEMBER}") from None
    except _UNREADABLE as error:
        raise TableError(f"{path}: its metadata cannot be read (corrupt file): {error}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise TableError(f"{path} is not an EMMA table (format is not {FORMAT!r})")
    version = meta.get("format_version")
    if version != FORMAT_VERSION:
        raise TableError(
            f"{path} has table format version {version!r}; this build reads version "
            f"{FORMAT_VERSION} only (retrain the table)"
        )
    return meta


def read_table_meta(path: str | os.PathLike[str]) -> Mapping[str, Any]:
    """The metadata of a table file (read-only), checked for format but not for arrays.

    For listings; use `load_table` before using the table.
    """
    p = table_path(path)
    with _open(p) as archive:
        return freeze(_read_meta(p, archive))


def _model_difference(saved: Any, running: Any, prefix: str = "") -> str:
    """The first configuration entry where two model dictionaries differ, in words."""
    if isinstance(saved, dict) and isinstance(running, dict):
        for key in sorted(set(saved) | set(running)):
            where = f"{prefix}.{key}" if prefix else key
            if key not in saved or key not in running:
                return where
            found = _model_difference(saved[key], running[key], where)
            if found:
                return found
        return ""
    if isinstance(saved, list) and isinstance(running, list):
        if len(saved) != len(running):
            return prefix
        for k, (a, b) in enumerate(zip(saved, running, strict=True)):
            found = _model_difference(a, b, f"{prefix}[{k}]")
            if found:
                return found
        return ""
    return "" if saved == running else prefix


def load_table(path: str | os.PathLike[str], model: Model | None = None) -> Table:
    """Read and check a table file; the running `model` defaults to `default_model()`.

    Raises `TableError` for a missing, truncated, corrupt, foreign-format or altered file
    (checksum), and `ModelMismatchError` when it was trained for another model. Either the
    whole table loads or nothing does.
    """
    if model is None:
        model = default_model()
    p = table_path(path)
    with _open(p) as archive:
        meta = _read_meta(p, archive)
        grid_meta = meta.get("grid")
        try:
            kind = str(grid_meta["kind"])  # type: ignore[index]
            shape = tuple(int(n) for n in grid_meta["shape"])  # type: ignore[index]
            if kind not in AXIS_NAMES or len(shape) != len(AXIS_NAMES[kind]):
                raise ValueError(f"grid kind {kind!r} with shape {shape}")
        except (TypeError, KeyError, ValueError) as error:
            raise TableError(f"{p}: its grid description is invalid: {error}") from None
        arrays: dict[str, np.ndarray] = {}
        for name, (dtype, want) in _expected(kind, shape).items():
            try:
                with archive.open(f"{name}.npy") as member:
                    array = np.lib.format.read_array(member, allow_pickle=False)
            except KeyError:
                raise TableError(f"{p}: array {name!r} is missing (truncated file?)") from None
            except _UNREADABLE as error:
                raise TableError(f"{p}: array {name!r} cannot be read (corrupt): {error}") from None
            if array.dtype != dtype or array.shape != want:
                raise TableError(
                    f"{p}: array {name!r} is {array.dtype} {array.shape}; expected {dtype} {want}"
                )
            arrays[name] = array
    if arrays_checksum(arrays) != meta.get("checksum_sha256"):
        raise TableError(f"{p}: the arrays fail their SHA-256 checksum (corrupt or altered file)")
    world = str(meta.get("world_hash", EMPTY_CONTENTS_HASH))
    if world != model.tank.contents_hash:
        raise ModelMismatchError(
            f"{p} was trained for another world (the tank's contents): its world hash is "
            f"{world[:12]}..., the station's world is {model.tank.contents_hash[:12]}...; a table "
            "is only used in the world it was trained in: train one for this world "
            "(emma train --world FILE)"
        )
    if meta.get("model_hash") != model.hash:
        where = _model_difference(meta.get("model"), thaw(model.to_dict()))
        detail = f" (first difference: {where})" if where else ""
        raise ModelMismatchError(
            f"{p} was trained for another robot/tank model{detail}: its model hash is "
            f"{str(meta.get('model_hash'))[:12]}..., the running model's is {model.hash[:12]}...; "
            "retrain the table for this model"
        )
    try:
        grid = Grid(
            kind,  # type: ignore[arg-type]
            tuple(arrays[f"axis_{n}"] for n in AXIS_NAMES[kind]),
            arrays["inside"],
            str(meta["grid"].get("name", "")),
        )
        return Table(
            grid=grid,
            q10=arrays["q10"],
            reached=arrays["reached"],
            error_ft=arrays["error_ft"],
            penalty=arrays["penalty"],
            reason=arrays["reason"],
            meta=meta,
        )
    except (ConfigurationError, ShapeError) as error:
        raise TableError(f"{p}: inconsistent table contents: {error}") from None
