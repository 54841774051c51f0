"""Planner speed: the paper-faithful naive planner against ours, on one paper-sized model, in one run.

Model: the default HeightModel (Conv1d 10→32, kernel 5, max-pool 2, 2-layer LSTM 64), one torch thread.
Naive: scipy's TNC with finite differences, the whole sequence re-run through the model for every evaluation
(in float64, so that its finite differences see a gradient at all; in float32 they see none). Ours: exact
gradients of the incremental model, alone and for a burst of 64 requests planned together. 130 steps, target 15 cm.
The last line is `planner: single=<ratio>x burst64=<ratio>x` (naive seconds per plan / ours).
"""

from __future__ import annotations

import copy
import time

import numpy as np
import torch
from burrowlab.learning.config import HeightModelConfig
from burrowlab.learning.dataset import Normaliser, TrialData
from burrowlab.learning.model import HeightModel
from burrowlab.planning.tnc import PlanRequest, naive_plan, plan, plan_batch

STEPS, BURST = 130, 64


def paper_sized_model() -> tuple[HeightModel, Normaliser]:
    torch.manual_seed(0)
    model = HeightModel(HeightModelConfig()).eval()
    rng = np.random.default_rng(0)
    data = TrialData([1], ["random"], [rng.normal(0, 40, (150, 10))], [rng.normal(30, 8, 150)])
    return model, Normaliser.fit(data)


def main() -> None:
    torch.set_num_threads(1)
    model, normaliser = paper_sized_model()
    request = PlanRequest(target_height_cm=15.0, steps=STEPS, seed=0)
    plan(model, normaliser, PlanRequest(target_height_cm=15.0, steps=3))  # warm-up

    start = time.perf_counter()
    naive = naive_plan(copy.deepcopy(model).double(), normaliser, request)
    naive_s = time.perf_counter() - start

    start = time.perf_counter()
    single = plan(model, normaliser, request)
    single_s = time.perf_counter() - start

    start = time.perf_counter()
    scipy_budget = plan(model, normaliser, request, max_evaluations_per_step=100)
    scipy_budget_s = time.perf_counter() - start

    requests = [PlanRequest(target_height_cm=15.0, steps=STEPS, seed=s) for s in range(BURST)]
    start = time.perf_counter()
    burst = plan_batch(model, normaliser, requests)
    burst_s = (time.perf_counter() - start) / BURST

    print(f"{STEPS}-step plans, paper-sized model, 1 torch thread")
    print(f"  naive (finite differences, whole sequence): {naive_s:8.2f} s/plan, {naive.evaluations:6d} evaluations")
    print(f"  ours, one plan                            : {single_s:8.3f} s/plan, {single.evaluations:6d} evaluations")
    print(f"  ours, burst of {BURST}, planned together       : {burst_s:8.4f} s/plan")
    ratio = naive_s / scipy_budget_s
    print(f"  ours, one plan, scipy's budget (100/step)   : {scipy_budget_s:8.3f} s/plan ({ratio:.0f}x)")
    for name, result in (("naive", naive), ("single", single), ("budget100", scipy_budget), ("burst[0]", burst[0])):
        print(
            f"  {name:>8}: mean objective {result.start_objective.mean():9.2f} at the start of a step -> "
            f"{result.final_objective.mean():9.2f} at its end"
        )
    print(f"planner: single={naive_s / single_s:.0f}x burst64={naive_s / burst_s:.0f}x")


if __name__ == "__main__":
    main()
