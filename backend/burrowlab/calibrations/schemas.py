from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, model_validator

from burrowlab.timeutil import UtcDateTime

# Physical bounds keep every fit finite: a magnetometer reads well under 1 T, the bed is 61 cm deep.
FieldNorm = Annotated[float, Field(gt=1e-3, le=1e6, description="||B|| in µT")]
Height = Annotated[float, Field(gt=0.0, le=1000.0, description="H in cm")]
K = Annotated[float, Field(gt=0.0, le=1e9, description="H = k / ||B||, cm·µT")]


class CalibrationCreate(BaseModel):
    """Either ``k`` directly, or ``points`` of measured (||B|| in µT, H in cm) to fit k by least squares."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = Field(min_length=1, max_length=200)
    k: K | None = None
    points: list[tuple[FieldNorm, Height]] | None = Field(
        None, min_length=2, max_length=100_000, description="[[field_norm_ut, height_cm], ...]"
    )
    activate: bool = Field(True, description="use it for the trials that run from now on")

    @model_validator(mode="after")
    def _k_or_points(self) -> CalibrationCreate:
        if (self.k is None) == (self.points is None):
            raise ValueError("give exactly one of 'k' or 'points'")
        return self


class CalibrationRead(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    k: float
    rmse_cm: float | None
    n_points: int
    active: bool
    created_at: UtcDateTime
