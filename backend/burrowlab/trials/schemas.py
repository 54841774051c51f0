from __future__ import annotations

from typing import Annotated, Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

from burrowlab.robot.gaits import EpsilonGreedyParams, RandomParams, SinusoidParams
from burrowlab.timeutil import UtcDateTime
from burrowlab.trials.models import TrialStatus

MAX_TRIALS_PER_BATCH = 1000

MAX_SEED = 2**32 - 1
Seed = Annotated[int, Field(ge=0, le=MAX_SEED, description="trial i of the batch gets seed + i")]
Duration = Annotated[float, Field(gt=0.0, le=600.0, description="seconds per trial")]
Rate = Annotated[float, Field(gt=0.0, le=100.0, description="samples per second")]
Count = Annotated[int, Field(ge=1, le=MAX_TRIALS_PER_BATCH, description="number of trials")]
BatchName = Annotated[str | None, Field(max_length=200, description="a label for people, e.g. 'fresh peanuts'")]
Notes = Annotated[str | None, Field(max_length=5000, description="free text kept with the batch")]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _Timed(_Request):
    name: BatchName = None
    notes: Notes = None
    seed: Seed = 0
    duration_s: Duration = 60.0
    rate_hz: Rate = 2.53

    @model_validator(mode="after")
    def _at_least_one_sample(self) -> Self:
        if self.duration_s * self.rate_hz < 1.0:
            raise ValueError("duration_s × rate_hz must be at least 1: a trial needs one whole sample period")
        return self


class _GaitBatch(_Timed):
    count: Count = 1


class RandomBatch(_GaitBatch):
    strategy: Literal["random"]
    params: RandomParams = RandomParams()


class SinusoidBatch(_GaitBatch):
    strategy: Literal["sinusoid"]
    params: SinusoidParams = SinusoidParams()


class EpsilonGreedyBatch(_GaitBatch):
    strategy: Literal["epsilon_greedy"]
    params: EpsilonGreedyParams = EpsilonGreedyParams()


class PresetBatch(_Timed):
    preset: Literal["paper"]


GaitBatch = RandomBatch | SinusoidBatch | EpsilonGreedyBatch


def _batch_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        return "preset" if "preset" in value else value.get("strategy")
    return getattr(value, "strategy", None) or ("preset" if hasattr(value, "preset") else None)


BatchCreate = Annotated[
    Annotated[RandomBatch, Tag("random")]
    | Annotated[SinusoidBatch, Tag("sinusoid")]
    | Annotated[EpsilonGreedyBatch, Tag("epsilon_greedy")]
    | Annotated[PresetBatch, Tag("preset")],
    Discriminator(
        _batch_kind,
        custom_error_type="invalid_strategy",
        custom_error_message=(
            "strategy: must be one of 'random', 'sinusoid', 'epsilon_greedy' (or give a 'preset': 'paper')"
        ),
    ),
]


class _Read(BaseModel):
    model_config = ConfigDict(from_attributes=True)


class BatchRead(_Read):
    id: int
    name: str | None
    notes: str | None
    strategy: str | None
    preset: str | None
    params: dict[str, Any]
    seed: int
    count: int
    duration_s: float
    rate_hz: float
    created_at: UtcDateTime
    status_counts: dict[TrialStatus, int]


class BatchCreated(BatchRead):
    trial_ids: list[int]


class BatchCancelled(BatchRead):
    dropped_trial_ids: list[int]


class TrialRead(_Read):
    id: int
    batch_id: int
    index_in_batch: int
    strategy: str
    params: dict[str, Any]
    seed: int
    rate_hz: float
    duration_s: float
    status: TrialStatus
    exit_reason: str | None
    calibration_id: int | None
    robot: str | None
    plan_id: int | None = Field(None, description="the plan this trial executed (strategy 'plan')")
    created_at: UtcDateTime
    started_at: UtcDateTime | None
    finished_at: UtcDateTime | None
    n_samples: int
    final_height_cm: float | None = Field(description="middle sensor, last sample")
    min_height_cm: float | None = Field(description="middle sensor, deepest sample")


class TrialPage(BaseModel):
    items: list[TrialRead]
    total: int
    limit: int
    offset: int


class SamplesRead(BaseModel):
    trial_id: int
    columns: list[str]
    samples: list[dict[str, float | int | None]]


class QueueRead(BaseModel):
    state: Literal["idle", "running", "paused"]
    current_trial_id: int | None
    queued: int
    robot: str
    estop: bool = Field(False, description="the emergency stop is latched (the queue takes no trial)")
    pause_reason: str | None = Field(None, description="why the queue paused itself (servo health), if it did")
    blocked_reason: str | None = Field(None, description="why no trial can start now (storage), if none can")


class AbortResult(BaseModel):
    aborted_trial_id: int


class StrategyInfo(BaseModel):
    name: str
    description: str
    params_schema: dict[str, Any]
    defaults: dict[str, Any]
