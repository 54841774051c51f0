"""One trial seed, independent random streams: the bed, sensor noise and the gait never share draws."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrialStreams:
    bed: np.random.Generator
    noise: np.random.Generator
    gait: np.random.Generator


def trial_streams(seed: int) -> TrialStreams:
    bed, noise, gait = np.random.SeedSequence(seed).spawn(3)
    return TrialStreams(
        bed=np.random.default_rng(bed), noise=np.random.default_rng(noise), gait=np.random.default_rng(gait)
    )
