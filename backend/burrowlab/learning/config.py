"""Torch-free pieces of the learning domain, so the API process can validate and describe models without torch."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable

from pydantic import BaseModel, ConfigDict, Field


class HeightModelConfig(BaseModel):
    """Hyper-parameters of the network and of its training."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    conv_channels: int = Field(32, ge=1, le=1024)
    kernel_size: int = Field(5, ge=1, le=64, description="conv window, samples")
    pool_size: int = Field(2, ge=1, le=64, description="max-pool window, samples (stride 1, causal)")
    dropout: float = Field(0.1, ge=0.0, lt=1.0)
    lstm_hidden: int = Field(64, ge=1, le=2048)
    lstm_layers: int = Field(2, ge=1, le=8)
    learning_rate: float = Field(3e-3, gt=0.0, le=1.0)
    weight_decay: float = Field(0.0, ge=0.0, le=1.0)
    batch_size: int = Field(16, ge=1, le=4096, description="trials per optimiser step")
    validation_fraction: float = Field(0.2, gt=0.0, lt=1.0, description="share of trials held out")
    patience: int = Field(20, ge=1, le=10000, description="epochs without a better validation loss before stopping")

    @property
    def receptive_field(self) -> int:
        """How many recent inputs the conv/max-pool front end sees."""
        return self.kernel_size + self.pool_size - 1


def dataset_digest(sample_counts: Iterable[tuple[int, int]]) -> str:
    """Identifies a dataset: a hash of its trial ids with their sample counts."""
    text = ";".join(f"{trial_id}:{n}" for trial_id, n in sorted(sample_counts))
    return hashlib.sha256(text.encode()).hexdigest()
