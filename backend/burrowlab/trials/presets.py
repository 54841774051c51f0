"""Named campaigns. ``paper`` reproduces the paper's 270 trials (DESIGN.md section 2)."""

from __future__ import annotations

from dataclasses import dataclass

from burrowlab.robot.gaits import EpsilonGreedyParams, GaitParams, GaitStrategy, RandomParams, SinusoidParams

PAPER_EPSILONS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
PAPER_SIGMAS_DEG = (15.0, 30.0)  # "low" and "medium"; the paper prints 15° for both, a typo
PAPER_AMPLITUDES_DEG = (15.0, 30.0, 45.0, 60.0, 75.0)  # the paper's list is cut off
PAPER_PITCH_SIGMAS_DEG = (0.0, 15.0)  # half the sinusoid trials keep pitch straight


@dataclass(frozen=True)
class PlannedTrial:
    strategy: GaitStrategy
    params: GaitParams


def paper_campaign() -> list[PlannedTrial]:
    """180 ε-greedy (9 ε × 2 σ × 10), 60 sinusoid (5 A × 2 pitch modes × 6) and 30 random trials."""
    trials = [
        PlannedTrial("epsilon_greedy", EpsilonGreedyParams(epsilon=eps, sigma_deg=sigma))
        for sigma in PAPER_SIGMAS_DEG
        for eps in PAPER_EPSILONS
        for _ in range(10)
    ]
    trials += [
        PlannedTrial("sinusoid", SinusoidParams(amplitude_deg=amp, pitch_sigma_deg=pitch))
        for amp in PAPER_AMPLITUDES_DEG
        for pitch in PAPER_PITCH_SIGMAS_DEG
        for _ in range(6)
    ]
    trials += [PlannedTrial("random", RandomParams()) for _ in range(30)]
    return trials


PRESETS = {"paper": paper_campaign}
