from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from burrowlab.learning.config import HeightModelConfig
from burrowlab.learning.models import ModelStatus
from burrowlab.robot.gaits import TrialStrategy
from burrowlab.timeutil import UtcDateTime

PositiveId = Annotated[int, Field(ge=1, le=2**63 - 1)]


class TrialFilter(BaseModel):
    """Which finished trials to learn from; every given criterion must hold. Empty: every finished trial."""

    model_config = ConfigDict(extra="forbid")

    batch_ids: list[PositiveId] | None = Field(None, max_length=10_000)
    strategies: list[TrialStrategy] | None = None


class TrainRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    trial_filter: TrialFilter = TrialFilter()
    epochs: int = Field(200, ge=1, le=10_000)
    seed: int = Field(0, ge=0, le=2**32 - 1)
    hyperparameters: HeightModelConfig = HeightModelConfig()
    resubmit_on_restart: bool = Field(False, description="train again if a restart interrupts the job")


class TrainAccepted(BaseModel):
    model_id: int
    job_id: int


class ModelRead(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    job_id: int
    status: ModelStatus
    hyperparameters: dict
    trial_filter: dict
    epochs: int
    seed: int
    n_trials: int
    n_samples: int
    dataset_digest: str
    validation_rmse_cm: float | None
    height_sd_cm: float | None = Field(description="spread of the validation heights, to compare the RMSE with")
    per_strategy_rmse_cm: dict[str, float] | None
    training_curve: dict[str, list[float]] | None
    epochs_run: int | None
    best_epoch: int | None
    weights_sha256: str | None
    code_version: str
    created_at: UtcDateTime
    finished_at: UtcDateTime | None
    aliases: list[str] = []


class ModelDetail(ModelRead):
    trial_ids: list[int]
    validation_trial_ids: list[int] | None


class AliasRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    alias: str = Field(pattern=r"^[a-z][a-z0-9_-]{0,63}$", description="e.g. champion")
