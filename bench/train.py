"""Training speed: samples/s of one epoch on a 45,000-sample dataset, against a one-trial-per-step baseline.

Both runs use the paper-sized default model (Conv1d 10→32, 2-layer LSTM 64) and one torch thread (what each
worker gets by default). The baseline feeds one trial per optimiser step, as a first implementation would;
BurrowLab batches trials (padding and masking the shorter ones).
"""

from __future__ import annotations

import time

import numpy as np
from burrowlab.learning.config import HeightModelConfig
from burrowlab.learning.dataset import TrialData
from burrowlab.learning.training import train_height_model

N_TRIALS, STEPS = 300, 150  # 45,000 samples


def synthetic_dataset() -> TrialData:
    rng = np.random.default_rng(0)
    inputs = [np.clip(rng.normal(0, 40, size=(STEPS, 10)), -120, 120) for _ in range(N_TRIALS)]
    heights = [45 - 0.1 * np.cumsum(np.abs(x).mean(axis=1)) / STEPS * 10 + rng.normal(0, 0.5, STEPS) for x in inputs]
    strategies = ["random"] * N_TRIALS
    return TrialData(list(range(1, N_TRIALS + 1)), strategies, inputs, heights)


def epoch_rate(data: TrialData, batch_size: int) -> float:
    config = HeightModelConfig(batch_size=batch_size, validation_fraction=0.01)
    start = time.perf_counter()
    train_height_model(data, config=config, epochs=1, seed=0, threads=1)
    seconds = time.perf_counter() - start
    return data.n_samples / seconds


def main() -> None:
    data = synthetic_dataset()
    train_height_model(data.subset(np.arange(4)), config=HeightModelConfig(), epochs=1, seed=0)  # warm-up
    baseline = epoch_rate(data, batch_size=1)
    batched = epoch_rate(data, batch_size=16)
    print(f"one training epoch on {data.n_samples:,} samples, default model, 1 torch thread")
    print(f"  baseline, one trial per step : {baseline:10,.0f} samples/s ({data.n_samples / baseline:.1f} s/epoch)")
    print(f"  batched, 16 trials per step  : {batched:10,.0f} samples/s ({data.n_samples / batched:.1f} s/epoch)")
    print(f"ratio batched/baseline = {batched / baseline:.1f}x")


if __name__ == "__main__":
    main()
