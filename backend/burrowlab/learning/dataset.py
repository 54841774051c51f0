"""From trials to tensors: a split by trial (never by sample), normalisation fitted on the training split only.

Pure numpy (torch only in ``to_tensors``): the API process loads the trials from the database
(``learning/service.py``) and hands a ``TrialData`` to the worker, which needs no database credentials.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from burrowlab.learning.config import dataset_digest

if TYPE_CHECKING:
    import torch


@dataclass(frozen=True)
class TrialData:
    """Per trial: its id, strategy, commanded angles (n_i, 10) in degrees and middle height (n_i,) in cm."""

    trial_ids: list[int]
    strategies: list[str]
    inputs: list[np.ndarray]
    heights: list[np.ndarray]

    def __post_init__(self) -> None:
        sizes = {len(self.trial_ids), len(self.strategies), len(self.inputs), len(self.heights)}
        if len(sizes) != 1:
            raise ValueError("trial ids, strategies, inputs and heights must have one entry per trial")
        for x, y in zip(self.inputs, self.heights, strict=True):
            if x.ndim != 2 or x.shape[1] != 10 or y.shape != (x.shape[0],):
                raise ValueError("each trial needs inputs (n, 10) and heights (n,)")

    @property
    def n_samples(self) -> int:
        return int(sum(len(y) for y in self.heights))

    def digest(self) -> str:
        """Identifies the dataset: a hash of the trial ids and their sample counts."""
        return dataset_digest((i, len(y)) for i, y in zip(self.trial_ids, self.heights, strict=True))

    def subset(self, indices: np.ndarray) -> TrialData:
        pick = [int(i) for i in indices]
        return TrialData(
            trial_ids=[self.trial_ids[i] for i in pick],
            strategies=[self.strategies[i] for i in pick],
            inputs=[self.inputs[i] for i in pick],
            heights=[self.heights[i] for i in pick],
        )


def split_by_trial(n_trials: int, validation_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of training and validation trials; at least one of each."""
    if n_trials < 2:
        raise ValueError("training needs at least two trials: one to learn from, one to validate on")
    order = np.random.default_rng(seed).permutation(n_trials)
    n_val = min(n_trials - 1, max(1, round(validation_fraction * n_trials)))
    return np.sort(order[n_val:]), np.sort(order[:n_val])


@dataclass(frozen=True)
class Normaliser:
    input_mean: np.ndarray  # (10,)
    input_std: np.ndarray  # (10,)
    height_mean: float
    height_std: float

    @classmethod
    def fit(cls, data: TrialData) -> Normaliser:
        x = np.concatenate(data.inputs)
        y = np.concatenate(data.heights)
        return cls(
            input_mean=x.mean(axis=0),
            input_std=np.maximum(x.std(axis=0), 1e-6),
            height_mean=float(y.mean()),
            height_std=max(float(y.std()), 1e-6),
        )

    def inputs(self, x: np.ndarray) -> np.ndarray:
        return (x - self.input_mean) / self.input_std

    def heights(self, y: np.ndarray) -> np.ndarray:
        return (y - self.height_mean) / self.height_std

    def heights_cm(self, y_normalised: np.ndarray) -> np.ndarray:
        return y_normalised * self.height_std + self.height_mean

    def to_dict(self) -> dict:
        return {
            "input_mean": self.input_mean.tolist(),
            "input_std": self.input_std.tolist(),
            "height_mean": self.height_mean,
            "height_std": self.height_std,
        }

    @classmethod
    def from_dict(cls, d: dict) -> Normaliser:
        return cls(
            input_mean=np.asarray(d["input_mean"]),
            input_std=np.asarray(d["input_std"]),
            height_mean=float(d["height_mean"]),
            height_std=float(d["height_std"]),
        )


@dataclass(frozen=True)
class Tensors:
    """Trials padded to the longest: inputs (trials, time, 10), targets and a mask (trials, time)."""

    inputs: torch.Tensor
    targets: torch.Tensor
    mask: torch.Tensor


def to_tensors(data: TrialData, normaliser: Normaliser) -> Tensors:
    import torch  # here, so that the API process can build datasets without loading torch

    longest = max(len(y) for y in data.heights)
    n = len(data.heights)
    x = np.zeros((n, longest, 10), dtype=np.float32)
    y = np.zeros((n, longest), dtype=np.float32)
    mask = np.zeros((n, longest), dtype=bool)
    for i, (inputs, heights) in enumerate(zip(data.inputs, data.heights, strict=True)):
        x[i, : len(heights)] = normaliser.inputs(inputs)
        y[i, : len(heights)] = normaliser.heights(heights)
        mask[i, : len(heights)] = True
    return Tensors(torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(mask))
