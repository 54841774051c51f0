"""The paper's results figure: middle-sensor height against motor actions, mean ± 1 sd per strategy."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from burrowlab.trials.models import Sample, Trial, TrialStatus


@dataclass(frozen=True)
class Band:
    strategy: str
    n_trials: int
    actions: np.ndarray  # motor action index (sample number)
    mean_cm: np.ndarray
    sd_cm: np.ndarray


def bands(curves: Iterable[tuple[str, np.ndarray]]) -> list[Band]:
    """Per strategy, mean and sd over trials at each action; trials may differ in length (shortest wins)."""
    grouped: dict[str, list[np.ndarray]] = defaultdict(list)
    for strategy, heights in curves:
        if len(heights):
            grouped[strategy].append(np.asarray(heights, dtype=float))
    result = []
    for strategy in sorted(grouped):
        runs = grouped[strategy]
        n = min(len(r) for r in runs)
        stacked = np.stack([r[:n] for r in runs])
        result.append(Band(strategy, len(runs), np.arange(n), stacked.mean(axis=0), stacked.std(axis=0, ddof=0)))
    return result


def stored_curves(session: Session) -> list[tuple[str, np.ndarray]]:
    """Middle-sensor height curves of every trial that completed."""
    rows = session.execute(
        select(Trial.id, Trial.strategy, Sample.height_mid_cm)
        .join(Sample, Sample.trial_id == Trial.id)
        .where(Trial.status == TrialStatus.succeeded)
        .order_by(Trial.id, Sample.seq)
    )
    curves: dict[int, tuple[str, list[float]]] = {}
    for trial_id, strategy, height in rows:
        curves.setdefault(trial_id, (strategy, []))[1].append(height)
    return [(strategy, np.array(heights)) for strategy, heights in curves.values()]


def plot_bands(result: list[Band], path: Path, *, target_cm: float | None = 15.0) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    for band in result:
        (line,) = ax.plot(band.actions, band.mean_cm, label=f"{band.strategy} (n={band.n_trials})")
        ax.fill_between(
            band.actions, band.mean_cm - band.sd_cm, band.mean_cm + band.sd_cm, color=line.get_color(), alpha=0.2
        )
    if target_cm is not None:
        ax.axhline(target_cm, color="k", linestyle="--", linewidth=1, label=f"target H = {target_cm:g} cm")
    ax.set_xlabel("motor actions")
    ax.set_ylabel("middle sensor height H (cm)")
    ax.set_title("Height against motor actions, mean ± 1 sd per strategy")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
