"""The tank's contents as one human-readable file: the world model.

A world file is TOML::

    format = "emma-world/1"
    name = "example-tank"
    revision = 1                      # bumped by every edit
    description = "what and when"

    [[object]]                        # a pipe, a riser, a thermocouple tree: any axis
    name = "pipe-a"
    kind = "cylinder"
    start_ft = [10.0, -30.0, 24.0]
    end_ft = [10.0, 30.0, 24.0]
    radius_ft = 0.5

    [[object]]
    name = "pump-housing"
    kind = "box"
    center_ft = [-15.0, 5.0, 4.0]
    size_ft = [3.0, 4.0, 8.0]
    yaw_deg = 30.0                    # turned about z (default 0)

    [waste]                           # the waste surface: a scan ...
    mesh = "example-waste.stl"        # STL / PLY / OBJ (triangles or a point cloud), beside
    spacing_ft = 1.0                  # this file, world frame; resampled on a grid
    units = "ft"                      # or "in", "m"

    # ... or a height map given as a grid (rows along y, heights in feet above the floor):
    # origin_ft = [-38.0, -38.0]
    # spacing_ft = 4.0
    # heights_ft = [[0.5, 0.6, ...], ...]

Identity: `World.hash` is a SHA-256 of the geometry only (objects and the waste surface's
grid), so a table trained for a world records it and is refused for another; `revision`
counts edits and `name` and `description` are for people. A bad file is refused with a
`WorldFileError` naming the file, the line and the field at fault, and what is allowed.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from emma.arm.model import Model
from emma.arm.tank import Box, Cylinder, Obstacle, TankConfig, WasteSurface, contents_hash
from emma.errors import ConfigurationError, WorldFileError
from emma.world.scan import waste_from_scan

FORMAT = "emma-world/1"
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"
"""Object and world names: a letter or digit, then letters, digits, '_', '.', '-' (64 max)."""
MAX_OBJECTS = 200
MAX_WASTE_NODES = 250_000
MESH_SUFFIXES = (".stl", ".ply", ".obj")
UNITS_FT = {"ft": 1.0, "in": 1.0 / 12.0, "m": 1.0 / 0.3048}

_TOP_KEYS = {"format", "name", "revision", "description", "object", "waste"}
_OBJECT_KEYS = {
    "cylinder": {"name", "kind", "start_ft", "end_ft", "radius_ft"},
    "box": {"name", "kind", "center_ft", "size_ft", "yaw_deg"},
}
_OPTIONAL = {"yaw_deg"}
_WASTE_GRID_KEYS = {"origin_ft", "spacing_ft", "heights_ft"}
_WASTE_MESH_KEYS = {"mesh", "spacing_ft", "units"}


@dataclass(frozen=True, eq=False)
class World:
    """The tank's contents: named objects and the waste surface (None: no waste)."""

    name: str = "empty"
    objects: tuple[Obstacle, ...] = ()
    waste: WasteSurface | None = None
    revision: int = 0
    description: str = ""
    waste_source: dict[str, Any] = field(default_factory=dict)
    """How the waste was given: {"mesh": file, "spacing_ft", "units"} or {"grid": True}."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "objects", tuple(self.objects))
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            twice = sorted({n for n in names if names.count(n) > 1})
            raise WorldFileError(f"object names must be unique; repeated: {twice}")

    # ---------------------------------------------------------------- identity

    @cached_property
    def hash(self) -> str:
        """SHA-256 of the geometry: every object's fields and the waste grid's digest."""
        return contents_hash(self.objects, self.waste)

    @property
    def is_empty(self) -> bool:
        return not self.objects and self.waste is None

    def describe(self) -> dict[str, Any]:
        """Plain data for the API, the UI and table metadata."""
        return {
            "name": self.name,
            "revision": self.revision,
            "hash": self.hash,
            "description": self.description,
            "objects": [asdict(o) for o in self.objects],
            "waste": None if self.waste is None else self.waste.describe(),
        }

    # ---------------------------------------------------------------- use

    def tank(self, base: TankConfig | None = None) -> TankConfig:
        """`base` (default: the SPEC's tank, empty) holding these contents; an object
        wholly outside the tank is refused."""
        base = TankConfig() if base is None else base
        for o in self.objects:
            x, y, z = o.center_ft
            dr = max(math.hypot(x, y) - base.radius_ft, 0.0)
            dz = max(-z, z - base.dome_apex_ft, 0.0)
            if math.hypot(dr, dz) > o.bounding_radius_ft:
                raise WorldFileError(
                    f"object {o.name!r} lies wholly outside the tank (radius "
                    f"{base.radius_ft:g} ft, floor 0 to dome apex {base.dome_apex_ft:g} ft); "
                    f"its centre is at ({x:g}, {y:g}, {z:g}) ft"
                )
        try:
            return replace(base, obstacles=self.objects, waste=self.waste)
        except ConfigurationError as error:
            raise WorldFileError(f"world {self.name!r} does not fit the tank: {error}") from None

    def model(self, base: Model | None = None) -> Model:
        """`base` (default: the SPEC's model) with its tank holding these contents."""
        base = Model() if base is None else base
        return replace(base, tank=self.tank(base.tank))

    # ---------------------------------------------------------------- edits

    def object(self, name: str) -> Obstacle:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)

    def with_object(self, obstacle: Obstacle) -> World:
        """A new revision with `obstacle` added, or replacing the object of its name."""
        objects = [o for o in self.objects if o.name != obstacle.name]
        index = next((k for k, o in enumerate(self.objects) if o.name == obstacle.name), None)
        objects.insert(len(objects) if index is None else index, obstacle)
        if len(objects) > MAX_OBJECTS:
            raise WorldFileError(f"a world holds at most {MAX_OBJECTS} objects")
        return replace(self, objects=tuple(objects), revision=self.revision + 1)

    def without_object(self, name: str) -> World:
        """A new revision without the object `name` (KeyError when there is none)."""
        self.object(name)
        kept = tuple(o for o in self.objects if o.name != name)
        return replace(self, objects=kept, revision=self.revision + 1)

    # ---------------------------------------------------------------- files

    def to_toml(self, *, self_contained: bool = False) -> str:
        """The world as a world file's text. A waste surface built from a mesh keeps its
        file reference, unless `self_contained` (its heights written out: the file then
        reads the same anywhere)."""
        lines = [
            "# EMMA world model: the tank's contents (feet). Format: emma/world/file.py.",
            f'format = "{FORMAT}"',
            f"name = {json.dumps(self.name)}",
            f"revision = {self.revision}",
            f"description = {json.dumps(self.description)}",
        ]
        for o in self.objects:
            lines += ["", "[[object]]", f"name = {json.dumps(o.name)}", f'kind = "{o.kind}"']
            if isinstance(o, Cylinder):
                lines += [
                    f"start_ft = {_numbers(o.start_ft)}",
                    f"end_ft = {_numbers(o.end_ft)}",
                    f"radius_ft = {o.radius_ft!r}",
                ]
            else:
                lines += [
                    f"center_ft = {_numbers(o.center_ft)}",
                    f"size_ft = {_numbers(o.size_ft)}",
                ]
                lines.append(f"yaw_deg = {o.yaw_deg!r}")
        if self.waste is not None:
            lines += ["", "[waste]"]
            if "mesh" in self.waste_source and not self_contained:
                lines += [
                    f"mesh = {json.dumps(self.waste_source['mesh'])}",
                    f"spacing_ft = {self.waste_source['spacing_ft']!r}",
                    f"units = {json.dumps(self.waste_source.get('units', 'ft'))}",
                ]
            else:
                if self.waste.source != "grid":  # where the heights came from
                    lines.append(f"source = {json.dumps(self.waste.source)}")
                lines += [
                    f"origin_ft = {_numbers(self.waste.origin_ft)}",
                    f"spacing_ft = {self.waste.spacing_ft!r}",
                    "heights_ft = [",
                    *(f"  {_numbers(row)}," for row in self.waste.heights_ft.tolist()),
                    "]",
                ]
        return "\n".join(lines) + "\n"


def _numbers(values: Iterable[float]) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


EMPTY = World()
"""The empty tank: the station's default world."""


# ------------------------------------------------------------------ loading


class _Lines:
    """Line numbers of a TOML text's keys, per section (`object` k, `waste`, top level)."""

    _HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z_]+)\s*\]\]?\s*(#.*)?$")
    _KEY = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=")

    def __init__(self, text: str) -> None:
        self._lines: dict[tuple[str, int, str], int] = {}
        self._sections: dict[tuple[str, int], int] = {}
        section, index = "", 0
        counts: dict[str, int] = {}
        for number, line in enumerate(text.splitlines(), start=1):
            header = self._HEADER.match(line)
            if header:
                section = header.group(2)
                index = counts.get(section, 0)
                counts[section] = index + 1
                self._sections[(section, index)] = number
                continue
            key = self._KEY.match(line)
            if key:
                self._lines.setdefault((section, index, key.group(1)), number)

    def of(self, section: str, index: int = 0, key: str | None = None) -> int | None:
        if key is not None and (section, index, key) in self._lines:
            return self._lines[(section, index, key)]
        return self._sections.get((section, index))


class _Reader:
    """Checks of one world file's data, each error with its line and field."""

    def __init__(self, source: str, text: str) -> None:
        self.source = source
        self.lines = _Lines(text)

    def fail(self, what: str, section: str = "", index: int = 0, key: str | None = None) -> None:
        line = self.lines.of(section, index, key)
        where = f"{self.source}:{line}" if line else self.source
        raise WorldFileError(f"{where}: {what}")

    def field_name(self, section: str, index: int, key: str) -> str:
        if section == "object":
            return f"object[{index}].{key}"
        return f"{section}.{key}" if section else key

    def number(self, table: Mapping[str, Any], key: str, section: str, index: int = 0) -> float:
        value = table[key]
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            self.fail(
                f"{self.field_name(section, index, key)} must be a finite number; got {value!r}",
                section, index, key,
            )  # fmt: skip
        return float(value)

    def vector(
        self, table: Mapping[str, Any], key: str, section: str, index: int, size: int
    ) -> tuple[float, ...]:
        value = table[key]
        ok = isinstance(value, list) and len(value) == size
        ok = ok and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
        if not ok:
            self.fail(
                f"{self.field_name(section, index, key)} must be {size} finite numbers "
                f"(feet); got {value!r}",
                section, index, key,
            )  # fmt: skip
        return tuple(float(v) for v in value)

    def keys(
        self, table: Mapping[str, Any], allowed: set[str], required: set[str], section: str,
        index: int = 0,
    ) -> None:  # fmt: skip
        what = f"object[{index}]" if section == "object" else (section or "the file")
        for key in table:
            if key not in allowed:
                self.fail(
                    f"{what}: unknown field {key!r}; allowed: {', '.join(sorted(allowed))}",
                    section, index, key,
                )  # fmt: skip
        missing = sorted(required - set(table))
        if missing:
            self.fail(f"{what}: missing {', '.join(missing)}", section, index)


def load_world(path: str | Path) -> World:
    """Read a world file; `WorldFileError` with the line and field of what is wrong."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise WorldFileError(f"{path}: no such world file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise WorldFileError(f"{path}: cannot be read as UTF-8 text: {error}") from None
    return parse_world(text, source=str(path), folder=path.parent)


def parse_world(text: str, *, source: str = "<world>", folder: Path | None = None) -> World:
    """A world from a world file's text; meshes are looked up in `folder`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise WorldFileError(f"{source}: not valid TOML: {error}") from None
    reader = _Reader(source, text)
    reader.keys(data, _TOP_KEYS, {"format", "name"}, "")
    if data["format"] != FORMAT:
        reader.fail(f"format must be {FORMAT!r}; got {data['format']!r}", "", 0, "format")
    name = data["name"]
    if not isinstance(name, str) or not re.match(NAME_PATTERN, name):
        reader.fail(f"name must match {NAME_PATTERN}; got {name!r}", "", 0, "name")
    revision = data.get("revision", 0)
    if isinstance(revision, bool) or not isinstance(revision, int) or revision < 0:
        reader.fail(f"revision must be an integer >= 0; got {revision!r}", "", 0, "revision")
    description = data.get("description", "")
    if not isinstance(description, str):
        reader.fail("description must be a string", "", 0, "description")
    raw_objects = data.get("object", [])
    if not isinstance(raw_objects, list) or len(raw_objects) > MAX_OBJECTS:
        reader.fail(f"object must be an array of at most {MAX_OBJECTS} [[object]] tables")
    objects = [_read_object(reader, raw, k) for k, raw in enumerate(raw_objects)]
    seen: dict[str, int] = {}
    for k, o in enumerate(objects):
        if o.name in seen:
            reader.fail(
                f"object[{k}].name {o.name!r} is already object[{seen[o.name]}]'s; names are "
                "unique", "object", k, "name",
            )  # fmt: skip
        seen[o.name] = k
    waste: WasteSurface | None = None
    waste_source: dict[str, Any] = {}
    if "waste" in data:
        waste, waste_source = _read_waste(reader, data["waste"], folder)
    world = World(
        name=name,
        objects=tuple(objects),
        waste=waste,
        revision=revision,
        description=description,
        waste_source=waste_source,
    )
    try:
        world.tank()
    except WorldFileError as error:  # the waste reaches above the wall top
        reader.fail(str(error), "waste")
    return world


def _read_object(reader: _Reader, raw: Any, k: int) -> Obstacle:
    if not isinstance(raw, dict):
        reader.fail(f"object[{k}] must be a table", "object", k)
    kind = raw.get("kind")
    if kind not in _OBJECT_KEYS:
        reader.fail(
            f"object[{k}].kind must be 'cylinder' or 'box'; got {kind!r}", "object", k, "kind"
        )
    allowed = _OBJECT_KEYS[kind]
    reader.keys(raw, allowed, allowed - _OPTIONAL, "object", k)
    name = raw["name"]
    if not isinstance(name, str) or not re.match(NAME_PATTERN, name):
        reader.fail(
            f"object[{k}].name must match {NAME_PATTERN}; got {name!r}", "object", k, "name"
        )
    try:
        if kind == "cylinder":
            radius = reader.number(raw, "radius_ft", "object", k)
            start = reader.vector(raw, "start_ft", "object", k, 3)
            end = reader.vector(raw, "end_ft", "object", k, 3)
            return Cylinder(name, start, end, radius)  # type: ignore[arg-type]
        center = reader.vector(raw, "center_ft", "object", k, 3)
        size = reader.vector(raw, "size_ft", "object", k, 3)
        yaw = reader.number(raw, "yaw_deg", "object", k) if "yaw_deg" in raw else 0.0
        return Box(name, center, size, yaw)  # type: ignore[arg-type]
    except ConfigurationError as error:
        key = next((key for key in sorted(allowed) if key in str(error)), None)
        reader.fail(f"object[{k}]: {error}", "object", k, key)
        raise  # unreachable: fail raises


def _read_waste(
    reader: _Reader, raw: Any, folder: Path | None
) -> tuple[WasteSurface, dict[str, Any]]:
    if not isinstance(raw, dict):
        reader.fail("waste must be a table", "waste")
    if "mesh" in raw:
        reader.keys(raw, _WASTE_MESH_KEYS, {"mesh"}, "waste")
        mesh = raw["mesh"]
        if not isinstance(mesh, str) or not mesh.lower().endswith(MESH_SUFFIXES):
            reader.fail(
                f"waste.mesh must be a file name ending {', '.join(MESH_SUFFIXES)}; got {mesh!r}",
                "waste", 0, "mesh",
            )  # fmt: skip
        spacing = reader.number(raw, "spacing_ft", "waste") if "spacing_ft" in raw else 1.0
        if not 0.1 <= spacing <= 10.0:
            reader.fail(
                f"waste.spacing_ft must be 0.1..10 ft; got {spacing}", "waste", 0, "spacing_ft"
            )
        units = raw.get("units", "ft")
        if units not in UNITS_FT:
            reader.fail(
                f"waste.units must be one of {', '.join(UNITS_FT)}; got {units!r}",
                "waste",
                0,
                "units",
            )
        path = (folder or Path.cwd()) / mesh
        try:
            surface = waste_from_scan(path, spacing_ft=spacing, scale=UNITS_FT[units])
        except WorldFileError as error:
            reader.fail(f"waste.mesh: {error}", "waste", 0, "mesh")
        return surface, {"mesh": mesh, "spacing_ft": spacing, "units": units}
    reader.keys(raw, _WASTE_GRID_KEYS | {"source"}, _WASTE_GRID_KEYS, "waste")
    source = raw.get("source", "grid")
    if not isinstance(source, str) or not 0 < len(source) <= 200:
        reader.fail("waste.source must be a name (1 to 200 characters)", "waste", 0, "source")
    origin = reader.vector(raw, "origin_ft", "waste", 0, 2)
    spacing = reader.number(raw, "spacing_ft", "waste")
    rows = raw["heights_ft"]
    ok = isinstance(rows, list) and len(rows) >= 2 and all(isinstance(r, list) for r in rows)
    ok = ok and len({len(r) for r in rows}) == 1 and len(rows[0]) >= 2
    if not ok:
        reader.fail(
            "waste.heights_ft must be rows of equal length (at least 2 x 2), one row per y",
            "waste", 0, "heights_ft",
        )  # fmt: skip
    if len(rows) * len(rows[0]) > MAX_WASTE_NODES:
        reader.fail(
            f"waste.heights_ft has more than {MAX_WASTE_NODES} nodes", "waste", 0, "heights_ft"
        )
    flat = [v for r in rows for v in r]
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in flat):
        reader.fail("waste.heights_ft must hold only numbers (feet)", "waste", 0, "heights_ft")
    try:
        surface = WasteSurface(
            (origin[0], origin[1]), spacing, np.array(rows, dtype=float), source=source
        )
    except ConfigurationError as error:
        reader.fail(f"waste: {error}", "waste", 0, "heights_ft")
    _require_covers_floor(reader, surface)
    return surface, {"grid": True}


def _require_covers_floor(reader: _Reader, surface: WasteSurface) -> None:
    radius = TankConfig().radius_ft
    x0, x1, y0, y1 = surface.extent_ft
    if x0 > -radius or y0 > -radius or x1 < radius or y1 < radius:
        reader.fail(
            f"waste: the height map covers x {x0:g}..{x1:g}, y {y0:g}..{y1:g} ft; it must cover "
            f"the tank's floor (-{radius:g}..{radius:g} ft in x and y)",
            "waste", 0, "origin_ft",
        )  # fmt: skip


def save_world(world: World, path: str | Path, *, self_contained: bool = False) -> None:
    """Write `world` as a world file (atomically: a temporary file renamed over it);
    `self_contained`: see `World.to_toml`."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_text(world.to_toml(self_contained=self_contained), encoding="utf-8")
    temporary.replace(path)
