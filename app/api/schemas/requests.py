"""What clients send. Feet and degrees, the unit in every field name; NaN and infinity
are refused everywhere, and so are unknown fields.

Types are strict: a number is a JSON number (never a string such as "30", never true or
false), a flag is true or false, a string is a string. pydantic's strict mode cannot be
used whole (FastAPI validates bodies in Python mode, where a strict tuple refuses a JSON
array), so each scalar says so itself: `Number`, `Integer`, `Flag`.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    field_validator,
)

from app.tables import check_table_name
from emma.model import INDEPENDENT_JOINT_NAMES

MAX_IK_POINTS = 10_000


def _json_number(value: Any) -> Any:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError("must be a JSON number (not a string, not true or false)")
    return value


Number = Annotated[float, BeforeValidator(_json_number)]
"""A JSON number: an integer or a decimal, nothing else."""
Integer = StrictInt
Flag = StrictBool

IndependentJointName = Literal[INDEPENDENT_JOINT_NAMES]  # type: ignore[valid-type]
TableName = Annotated[str, Field(max_length=64), AfterValidator(check_table_name)]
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


class JointsIn(Request):
    angles_deg: dict[IndependentJointName, Number] = Field(
        min_length=1,
        description="Targets of any subset of the 11 independent joints, by name (deg).",
        examples=[{"stage1_pitch": 30.0, "mast_roll": 10.0}],
    )


class SpeedIn(Request):
    speed_scale: Number = Field(
        gt=0.0, le=1.0, description="Fraction of the velocity limits and TCP speed, (0, 1]."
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


class PlaneGridIn(Request):
    """A grid in the mast-angle-0 plane: x radial from the axis, z up (ft)."""

    kind: Literal["plane"] = "plane"
    x_range_ft: tuple[Coordinate, Coordinate] = (15.0, 36.0)
    z_range_ft: tuple[Coordinate, Coordinate] = (1.0, 29.0)
    spacing_ft: Number = Field(default=1.0, gt=0.0, le=50.0)

    @field_validator("x_range_ft", "z_range_ft")
    @classmethod
    def _increasing(cls, value: tuple[float, float]) -> tuple[float, float]:
        if value[0] > value[1]:
            raise ValueError("a range is [start_ft, stop_ft] with start_ft <= stop_ft")
        return value


class DomeGridIn(Request):
    """The region under the dome (z 30 to 38 ft), nodes inside the dome with clearance."""

    kind: Literal["dome"]
    spacing_ft: Number = Field(default=1.0, gt=0.0, le=50.0)


SettingValue = bool | int | float | str | None | list[Any] | dict[str, Any]


class TrainingJobIn(Request):
    name: TableName = Field(description="Name of the table the job writes.")
    grid: PlaneGridIn | DomeGridIn = Field(default_factory=PlaneGridIn, discriminator="kind")
    profile: str = Field(default="default", max_length=64, description="Constraint profile.")
    seed: Integer = Field(default=0, ge=0, le=2**32 - 1)
    settings: dict[str, SettingValue] = Field(
        default_factory=dict,
        description="Trainer settings by name (emma.trainer.TrainerSettings); others default.",
    )

    @field_validator("settings")
    @classmethod
    def _finite(cls, value: dict[str, Any]) -> dict[str, Any]:
        _require_finite(value, "settings")
        return value

    def to_spec(self) -> dict[str, Any]:
        """The job spec that the runner stores and the worker runs."""
        return self.model_dump(mode="json")


def _require_finite(value: Any, where: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where} must hold finite numbers only")
    if isinstance(value, dict):
        for key, item in value.items():
            _require_finite(item, f"{where}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _require_finite(item, f"{where}[{i}]")
