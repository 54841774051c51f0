from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from burrowlab.api_types import MAX_DB_INT
from burrowlab.planning.models import LoopPhase, LoopStatus, PlanStatus
from burrowlab.timeutil import UtcDateTime

BED_DEPTH_CM = 61.0


class PlanCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, protected_namespaces=())

    target_height_cm: float = Field(15.0, gt=0.0, lt=BED_DEPTH_CM, description="middle-sensor height to reach")
    steps: int = Field(130, ge=1, le=1000)
    model_id: int | None = Field(None, ge=1, le=MAX_DB_INT, description='default: the model with the alias "champion"')
    perturb_scale: float = Field(
        20.0, ge=0.0, le=360.0, description="servo degrees; start = previous + U(-.5, .5)·this"
    )
    seed: int = Field(0, ge=0, le=2**32 - 1)
    method: Literal["paper_tnc"] = "paper_tnc"
    rate_hz: float = Field(2.53, gt=0.0, le=100.0, description="the rate its execution plays the steps at")
    max_evaluations_per_step: int = Field(25, ge=1, le=10_000, description="TNC's budget; scipy's default is 100")


class PlanBurstCreate(BaseModel):
    """Several plans optimised together in one vectorised pass (one job); they must have the same number of steps."""

    model_config = ConfigDict(extra="forbid")

    requests: list[PlanCreate] = Field(min_length=1, max_length=256)


class PlanAccepted(BaseModel):
    plan_id: int
    job_id: int


class PlanBurstAccepted(BaseModel):
    plan_ids: list[int]
    job_id: int


class Execution(BaseModel):
    trial_id: int
    status: str
    measured_height_cm: list[float]
    final_measured_cm: float | None
    final_predicted_cm: float | None
    final_error_cm: float | None = Field(description="measured − predicted at the last measured step")
    rmse_cm: float | None = Field(description="predicted against measured over the steps measured so far")


class PlanRead(BaseModel):
    model_config = ConfigDict(from_attributes=True, protected_namespaces=())

    id: int
    job_id: int
    model_id: int | None
    status: PlanStatus
    method: str
    target_height_cm: float
    steps: int
    perturb_scale: float
    seed: int
    rate_hz: float
    start_objective_mean: float | None
    final_objective_mean: float | None
    seconds: float | None
    created_at: UtcDateTime
    finished_at: UtcDateTime | None


class PlanDetail(PlanRead):
    positions_deg: list[list[float]] | None = Field(description="steps × 10, joint degrees, 0 = straight")
    predicted_height_cm: list[float] | None
    executions: list[Execution] = []


class ExecuteRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    count: int = Field(1, ge=1, le=100, description="executions, each in a fresh bed")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="execution i gets seed + i")


class ExecuteAccepted(BaseModel):
    plan_id: int
    batch_id: int
    trial_ids: list[int]


class LoopCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, protected_namespaces=())

    target_height_cm: float = Field(15.0, gt=0.0, lt=BED_DEPTH_CM)
    rounds: int = Field(3, ge=1, le=100)
    executions_per_round: int = Field(5, ge=1, le=100)
    steps: int = Field(130, ge=1, le=1000)
    seed: int = Field(0, ge=0, le=2**32 - 1)
    epochs: int = Field(100, ge=1, le=10_000, description="for each retraining")
    model_id: int | None = Field(
        None, ge=1, le=MAX_DB_INT, description='model of the first round; default: alias "champion"'
    )


class LoopRead(BaseModel):
    model_config = ConfigDict(from_attributes=True, protected_namespaces=())

    id: int
    target_height_cm: float
    rounds: int
    executions_per_round: int
    steps: int
    seed: int
    epochs: int
    status: LoopStatus
    phase: LoopPhase
    current_round: int
    model_id: int | None
    history: list[dict] = Field(description="per round: model, plan, trials, hit_rate, model_rmse_cm, retrained model")
    error: str | None
    created_at: UtcDateTime
    finished_at: UtcDateTime | None
