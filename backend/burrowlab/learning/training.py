"""Training the height model: the body of a training job. Runs in a Dask worker; pure (no DB, no web)."""

from __future__ import annotations

import copy
import io
import math
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch

from burrowlab.learning.config import HeightModelConfig
from burrowlab.learning.dataset import Normaliser, Tensors, TrialData, split_by_trial, to_tensors
from burrowlab.learning.model import HeightModel

WEIGHTS_FORMAT = 1


class Progress(Protocol):
    def report(self, progress: float, *, step: str | None = None, **metrics: float) -> None: ...

    def raise_if_cancelled(self) -> None: ...


class NoProgress:
    def report(self, progress: float, *, step: str | None = None, **metrics: float) -> None:
        pass

    def raise_if_cancelled(self) -> None:
        pass


@dataclass
class TrainingResult:
    weights: bytes
    epochs_run: int
    best_epoch: int
    stopped_early: bool
    validation_rmse_cm: float
    per_strategy_rmse_cm: dict[str, float]
    height_sd_cm: float  # spread of the validation heights: what an RMSE is to be compared with
    train_trial_ids: list[int]
    validation_trial_ids: list[int]
    curve: dict[str, list[float]] = field(default_factory=dict)
    seconds: float = 0.0


def _masked_mse(prediction: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    return ((prediction - target) ** 2 * mask).sum() / mask.sum().clamp(min=1)


def _rmse_cm(model: HeightModel, tensors: Tensors, normaliser: Normaliser) -> np.ndarray:
    """Squared errors (cm²) per valid sample, in trial order."""
    model.eval()
    with torch.no_grad():
        prediction = model(tensors.inputs)
    errors = (prediction - tensors.targets) * normaliser.height_std
    return (errors**2).numpy(), tensors.mask.numpy()


def train_height_model(
    data: TrialData,
    *,
    config: HeightModelConfig,
    epochs: int,
    seed: int,
    progress: Progress | None = None,
    threads: int = 1,
) -> TrainingResult:
    """Fit on a seeded split by trial; early stopping on validation loss; the best epoch's weights are kept."""
    progress = progress or NoProgress()
    started = time.perf_counter()
    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    train_idx, val_idx = split_by_trial(len(data.trial_ids), config.validation_fraction, seed)
    train, validation = data.subset(train_idx), data.subset(val_idx)
    normaliser = Normaliser.fit(train)
    train_t, val_t = to_tensors(train, normaliser), to_tensors(validation, normaliser)

    model = HeightModel(config)
    optimiser = torch.optim.Adam(model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    generator = torch.Generator().manual_seed(seed)
    curve: dict[str, list[float]] = {"epoch": [], "train_loss": [], "val_loss": [], "val_rmse_cm": []}
    best_loss, best_epoch, best_state = math.inf, 0, copy.deepcopy(model.state_dict())
    n_train = train_t.inputs.shape[0]
    epoch = 0
    for epoch in range(1, epochs + 1):
        model.train()
        order = torch.randperm(n_train, generator=generator)
        total, weight = 0.0, 0.0
        for start in range(0, n_train, config.batch_size):
            progress.raise_if_cancelled()
            pick = order[start : start + config.batch_size]
            optimiser.zero_grad()
            loss = _masked_mse(model(train_t.inputs[pick]), train_t.targets[pick], train_t.mask[pick])
            loss.backward()
            optimiser.step()
            samples = float(train_t.mask[pick].sum())
            total, weight = total + loss.item() * samples, weight + samples
        model.eval()
        with torch.no_grad():
            val_loss = float(_masked_mse(model(val_t.inputs), val_t.targets, val_t.mask))
        train_loss = total / max(weight, 1.0)
        val_rmse = math.sqrt(val_loss) * normaliser.height_std
        for key, value in (
            ("epoch", epoch),
            ("train_loss", train_loss),
            ("val_loss", val_loss),
            ("val_rmse_cm", val_rmse),
        ):
            curve[key].append(float(value))
        if val_loss < best_loss:
            best_loss, best_epoch, best_state = val_loss, epoch, copy.deepcopy(model.state_dict())
        progress.report(
            epoch / epochs,
            step=f"epoch {epoch}/{epochs}",
            epoch=epoch,
            train_loss=train_loss,
            val_loss=val_loss,
            val_rmse_cm=val_rmse,
        )
        if epoch - best_epoch >= config.patience:
            break

    model.load_state_dict(best_state)
    squared, mask = _rmse_cm(model, val_t, normaliser)
    per_strategy: dict[str, float] = {}
    for strategy in sorted(set(validation.strategies)):
        rows = [i for i, s in enumerate(validation.strategies) if s == strategy]
        per_strategy[strategy] = float(np.sqrt(squared[rows][mask[rows]].mean()))
    val_heights = np.concatenate(validation.heights)
    buffer = io.BytesIO()
    torch.save(
        {
            "format": WEIGHTS_FORMAT,
            "config": config.model_dump(),
            "normaliser": normaliser.to_dict(),
            "state_dict": model.state_dict(),
        },
        buffer,
    )
    return TrainingResult(
        weights=buffer.getvalue(),
        epochs_run=epoch,
        best_epoch=best_epoch,
        stopped_early=epoch < epochs,
        validation_rmse_cm=float(np.sqrt(squared[mask].mean())),
        per_strategy_rmse_cm=per_strategy,
        height_sd_cm=float(val_heights.std()),
        train_trial_ids=train.trial_ids,
        validation_trial_ids=validation.trial_ids,
        curve=curve,
        seconds=time.perf_counter() - started,
    )


def load_weights(blob: bytes) -> tuple[HeightModel, Normaliser]:
    """A trained model, ready for inference, from the bytes ``train_height_model`` produced."""
    saved = torch.load(io.BytesIO(blob), weights_only=True)
    if saved.get("format") != WEIGHTS_FORMAT:
        raise ValueError(f"unknown weights format {saved.get('format')!r}")
    model = HeightModel(HeightModelConfig(**saved["config"]))
    model.load_state_dict(saved["state_dict"])
    model.eval()
    return model, Normaliser.from_dict(saved["normaliser"])
