"""What clients send. Feet and degrees, the unit in every field name; NaN and infinity
are refused everywhere, and so are unknown fields.

Types are strict: a number is a JSON number (never a string such as "30", never true or
false), a flag is true or false, a string is a string. pydantic's strict mode cannot be
used whole (FastAPI validates bodies in Python mode, where a strict tuple refuses a JSON
array), so each scalar says so itself: `Number`, `Integer`, `Flag`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, Any, Literal, get_type_hints

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    StrictInt,
    create_model,
)

from app.tables import TABLE_NAME_PATTERN, check_table_name
from emma import default_model
from emma.arm.spec import INDEPENDENT_JOINT_NAMES
from emma.control.controller import MIN_SPEED_SCALE
from emma.training.profiles import PROFILES
from emma.training.tiles import DEFAULT_TILE_NODES, TILE_NODES_RANGE
from emma.training.trainer import SETTING_RANGES, WHOLE_SETTINGS, TrainerSettings

MAX_IK_POINTS = 10_000


Number = Annotated[float, Strict()]
"""A JSON number: an integer or a decimal, nothing else (strict: no "30", no true)."""
Integer = StrictInt
Flag = StrictBool

IndependentJointName = Literal[INDEPENDENT_JOINT_NAMES]  # type: ignore[valid-type]
# The pattern is in the schema for clients; `check_table_name` enforces it, in words.
TableName = Annotated[
    str,
    Field(max_length=64, json_schema_extra={"pattern": TABLE_NAME_PATTERN}),
    AfterValidator(check_table_name),
]
# A coordinate anywhere near the tank; the controller and the IK judge reachability.
Coordinate = Annotated[Number, Field(ge=-1000.0, le=1000.0)]


class Request(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class ModeIn(Request):
    mode: Literal["robotic", "teleop", "stopped"] = Field(
        description="robotic: follow the target; teleop: follow the joint targets; stopped."
    )


class PointIn(Request):
    x_ft: Coordinate
    y_ft: Coordinate
    z_ft: Coordinate


class TargetIn(PointIn):
    """A TCP target in the world frame (ft); the arm goes there in robotic mode."""


ServoRate = Annotated[Number, Field(ge=-10.0, le=10.0)]
"""A TCP rate (ft/s); the controller caps the speed at the TCP speed limit."""


class ServoIn(Request):
    """One servo command of a jog (robotic mode): the TCP's velocity, held for 0.2 s
    (`servo_timeout_s`) unless sent again; zeros let go."""

    velocity_ft_s: list[ServoRate] = Field(
        min_length=3,
        max_length=3,
        description="The TCP's velocity in `frame` (ft/s): tank x, y, z; tool x, y, z (the "
        "gripper's axes as the jog began, z along the gripper); cylindrical radial, around "
        "the mast (ft/s along the circle), vertical. The speed is capped at the TCP speed "
        "limit times the speed scale.",
    )
    frame: Literal["tank", "tool", "cylindrical"] = "tank"
    gripper_deg_s: Annotated[Number, Field(ge=-60.0, le=60.0)] = Field(
        default=0.0, description="Opening rate of the jaws (deg/s; negative closes)."
    )


def _joint_limits_schema(schema: dict[str, Any]) -> None:
    """Each joint's name and limits (deg, the default model's) in the schema."""
    model = default_model()
    lower = [math.degrees(v) for v in model.independent_lower]
    upper = [math.degrees(v) for v in model.independent_upper]
    schema["properties"] = {
        name: {"type": "number", "minimum": round(lo, 9), "maximum": round(hi, 9)}
        for name, lo, hi in zip(INDEPENDENT_JOINT_NAMES, lower, upper, strict=True)
    }
    schema["additionalProperties"] = False
    schema.pop("propertyNames", None)


class JointsIn(Request):
    angles_deg: dict[IndependentJointName, Number] = Field(
        min_length=1,
        description=(
            "Targets of any subset of the 11 independent joints, by name (deg), each within "
            "its limits (an angle outside them is refused, never clamped)."
        ),
        examples=[{"stage1_pitch": 30.0, "mast_roll": 10.0}],
        json_schema_extra=_joint_limits_schema,
    )


class RegionIn(Request):
    """A rectangle of the tank's floor (ft, world x and y)."""

    x_min_ft: Coordinate
    x_max_ft: Coordinate
    y_min_ft: Coordinate
    y_max_ft: Coordinate


class SweepIn(Request):
    """A sweep over the waste: a raster of lines over `region`, at `standoff_ft` above the
    surface, lines at most `spacing_ft` apart."""

    region: RegionIn
    spacing_ft: Number = Field(default=1.0, ge=0.1, le=10.0)
    standoff_ft: Number = Field(default=1.0, ge=0.25, le=10.0)


Vector = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
Size = Annotated[Number, Field(gt=0.0, le=100.0)]


class CylinderIn(Request):
    """A cylinder of any axis (a pipe, a riser, a thermocouple tree), flat ends (ft)."""

    kind: Literal["cylinder"]
    start_ft: Vector = Field(description="One end of its axis (x, y, z).")
    end_ft: Vector = Field(description="The other end of its axis (not the same point).")
    radius_ft: Size


class BoxIn(Request):
    """A box, turned about z by `yaw_deg` (ft)."""

    kind: Literal["box"]
    center_ft: Vector
    size_ft: Annotated[list[Size], Field(min_length=3, max_length=3)] = Field(
        description="Sizes along its own axes (x, y, z)."
    )
    yaw_deg: Annotated[Number, Field(ge=-360.0, le=360.0)] = 0.0


ObjectIn = Annotated[CylinderIn | BoxIn, Field(discriminator="kind")]


class SpeedIn(Request):
    speed_scale: Number = Field(
        ge=MIN_SPEED_SCALE,
        le=1.0,
        description=(
            f"Fraction of the velocity limits and TCP speed, {MIN_SPEED_SCALE:g} to 1 (below "
            "that the arm would seem stopped while it is not)."
        ),
    )


class IKIn(Request):
    points_ft: list[tuple[Coordinate, Coordinate, Coordinate]] = Field(
        min_length=1,
        max_length=MAX_IK_POINTS,
        description=f"World points [x_ft, y_ft, z_ft], 1 to {MAX_IK_POINTS}.",
        examples=[[[25.0, 0.0, 10.0]]],
    )
    refine: Flag = Field(default=True, description="Damped least-squares refinement.")
    include_raw: Flag = Field(
        default=False, description="Also answer the interpolated angles before refinement."
    )


class ActivateTableIn(Request):
    name: TableName


def _increasing(value: tuple[float, float]) -> tuple[float, float]:
    if value[0] > value[1]:
        raise ValueError("a range is [start_ft, stop_ft] with start_ft <= stop_ft")
    return value


Range = Annotated[tuple[Coordinate, Coordinate], AfterValidator(_increasing)]
"""[start_ft, stop_ft], start <= stop."""


class PlaneGridIn(Request):
    """A grid in the mast-angle-0 plane: x radial from the axis, z up (ft)."""

    kind: Literal["plane"]
    x_range_ft: Range = (15.0, 36.0)
    z_range_ft: Range = (1.0, 29.0)
    spacing_ft: Number = Field(default=1.0, gt=0.0, le=50.0)


class DomeGridIn(Request):
    """The region under the dome (z 30 to 38 ft), nodes inside the dome with clearance."""

    kind: Literal["dome"]
    spacing_ft: Number = Field(default=1.0, gt=0.0, le=50.0)


def _trainer_settings_model() -> type[BaseModel]:
    """`TrainerSettings` as a request schema: each field optional, its type strict and its
    range the trainer's own (`emma.training.trainer.SETTING_RANGES`)."""
    hints = get_type_hints(TrainerSettings)
    fields: dict[str, Any] = {}
    for field in dataclasses.fields(TrainerSettings):
        kind = hints[field.name]
        low, high = SETTING_RANGES.get(field.name, (None, None))
        if field.name in WHOLE_SETTINGS:
            kind = Integer
        elif kind is float:
            kind = Number
        elif kind is bool:
            kind = Flag
        fields[field.name] = (kind | None, Field(default=None, ge=low, le=high))
    model: type[BaseModel] = create_model(
        "TrainerSettingsIn",
        __base__=Request,
        __doc__="emma.training.trainer.TrainerSettings",
        **fields,
    )
    return model


TrainerSettingsIn = _trainer_settings_model()


class VolumeGridIn(Request):
    """A 3-D grid over the ring the arm reaches (r, z ranges, ft), nodes inside the tank
    and clear of its contents: the table for a tank with contents."""

    kind: Literal["volume"]
    r_range_ft: Range = (15.0, 36.0)
    z_range_ft: Range = (1.0, 29.0)
    spacing_ft: Number = Field(default=2.0, gt=0.0, le=50.0)


class BackendIn(Request):
    """Where the job's tiles train (emma.training.backends)."""

    kind: Literal["inline", "local", "ray"] = Field(
        default="local",
        description="local: a process pool on the station's machine; ray: the Ray cluster "
        "the station is configured with (EMMA_RAY_ADDRESS; the [ray] extra); inline: in the "
        "job's own process.",
    )
    workers: Integer | None = Field(
        default=None, ge=1, le=1024, description="Processes or Ray CPUs; none: every core."
    )


class TrainingJobIn(Request):
    name: TableName = Field(description="Name of the table the job writes.")
    grid: PlaneGridIn | DomeGridIn | VolumeGridIn = Field(
        default_factory=lambda: PlaneGridIn(kind="plane"), discriminator="kind"
    )
    from_table: TableName | None = Field(
        default=None,
        description="Incremental retraining: the volume table to start from, trained in an "
        "earlier world this station ran; only the nodes the world's changes touch are "
        "retrained (the grid is that table's).",
    )
    profile: Literal[tuple(PROFILES)] = Field(  # type: ignore[valid-type]
        default="default", description="Constraint profile (emma.training.profiles)."
    )
    seed: Integer = Field(default=0, ge=0, le=2**32 - 1)
    settings: TrainerSettingsIn = Field(  # type: ignore[valid-type]
        default_factory=TrainerSettingsIn,
        description=(
            "Trainer settings by name (emma.training.trainer.TrainerSettings); others default."
        ),
    )
    backend: BackendIn = Field(
        default_factory=BackendIn,
        description="Where the tiles train: the same table on every backend (emma.training.tiles).",
    )
    tile_nodes: Integer = Field(
        default=DEFAULT_TILE_NODES,
        ge=TILE_NODES_RANGE[0],
        le=TILE_NODES_RANGE[1],
        description="Nodes per tile (of its box): a grid this small trains as one tile.",
    )

    def to_spec(self) -> dict[str, Any]:
        """The job spec that the runner stores and the worker runs (settings given only)."""
        spec = self.model_dump(mode="json", exclude={"settings"})
        settings: BaseModel = self.settings
        spec["settings"] = settings.model_dump(mode="json", exclude_none=True)
        return spec


def _require_finite(value: Any, where: str) -> None:  # pragma: no cover - kept for reuse
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where} must hold finite numbers only")
    if isinstance(value, dict):
        for key, item in value.items():
            _require_finite(item, f"{where}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _require_finite(item, f"{where}[{i}]")
