"""What a plan is asked for; torch-free so the API process can build requests without loading torch."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlanRequest:
    target_height_cm: float
    steps: int = 130
    perturb_scale: float = 20.0
    seed: int = 0
    # TNC's function-evaluation budget per step. scipy's default for 10 variables is 100; with exact gradients
    # 25 reach the same plans in prediction (docs/decisions.md), four times faster.
    max_evaluations_per_step: int = 25
    # The furthest a motor may move in one step (servo degrees); None keeps the paper's bounds, [0, 360] every
    # step. Plans served over REST set it from the servos' speed at the plan's rate, so they can be executed.
    max_step_deg: float | None = None
