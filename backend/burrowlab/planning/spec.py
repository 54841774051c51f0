"""What a plan is asked for; torch-free so the API process can build requests without loading torch."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlanRequest:
    target_height_cm: float
    steps: int = 130
    perturb_scale: float = 20.0
    seed: int = 0
