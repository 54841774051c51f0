"""The planning task as a Dask worker runs it: weights in, plans out."""

from __future__ import annotations

from dataclasses import dataclass

from burrowlab.planning.spec import PlanRequest


@dataclass(frozen=True)
class PlanPayload:
    weights: bytes
    requests: list[PlanRequest]
    torch_threads: int


def plan_task(context, payload: PlanPayload) -> list[dict]:  # type: ignore[no-untyped-def]
    import torch

    from burrowlab.learning.training import load_weights
    from burrowlab.planning.tnc import plan_batch

    torch.set_num_threads(payload.torch_threads)
    model, normaliser = load_weights(payload.weights)
    plans = plan_batch(model, normaliser, payload.requests, progress=context)
    return [
        {
            "positions_deg": p.positions_deg.tolist(),
            "predicted_height_cm": p.predicted_height_cm.tolist(),
            "start_objective_mean": float(p.start_objective.mean()),
            "final_objective_mean": float(p.final_objective.mean()),
            "seconds": p.seconds,
        }
        for p in plans
    ]
