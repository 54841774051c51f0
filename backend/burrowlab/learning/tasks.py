"""The training task as Dask runs it in a worker (imported there by name; torch is imported only there)."""

from __future__ import annotations

from dataclasses import dataclass

from burrowlab.learning.config import HeightModelConfig
from burrowlab.learning.dataset import TrialData


@dataclass(frozen=True)
class TrainPayload:
    data: TrialData
    config: HeightModelConfig
    epochs: int
    seed: int
    torch_threads: int


def train_task(context, payload: TrainPayload):  # type: ignore[no-untyped-def]
    from burrowlab.learning.training import train_height_model

    return train_height_model(
        payload.data,
        config=payload.config,
        epochs=payload.epochs,
        seed=payload.seed,
        progress=context,
        threads=payload.torch_threads,
    )
