"""The planner: exact, incremental, batched; it lowers its objective; bounds, clipping and seeding hold."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from burrowlab.learning.config import HeightModelConfig
from burrowlab.learning.dataset import Normaliser, TrialData
from burrowlab.learning.model import HeightModel
from burrowlab.planning.tnc import (
    SERVO_HIGH,
    SERVO_LOW,
    IncrementalModel,
    PlanRequest,
    full_sequence_height,
    naive_plan,
    plan,
    plan_batch,
)
from scipy.optimize import minimize


@pytest.fixture(scope="module")
def small_model() -> tuple[HeightModel, Normaliser]:
    torch.manual_seed(0)
    model = HeightModel(HeightModelConfig(conv_channels=8, lstm_hidden=12, kernel_size=4, pool_size=3)).eval()
    rng = np.random.default_rng(0)
    data = TrialData(
        [1, 2],
        ["random"] * 2,
        [rng.normal(0, 40, (50, 10)) for _ in range(2)],
        [rng.normal(30, 8, 50) for _ in range(2)],
    )
    return model, Normaliser.fit(data)


def test_incremental_and_batched_evaluations_equal_the_whole_sequence(small_model):
    model, normaliser = small_model
    reference = copy.deepcopy(model).double()
    sequences = np.random.default_rng(1).uniform(40, 320, size=(4, 25, 10))
    state = IncrementalModel(model, normaliser, batch=4)
    for t in range(25):
        candidate = np.random.default_rng(t).uniform(0, 360, size=(4, 10))
        expected = (
            full_sequence_height(
                reference, normaliser, torch.tensor(np.concatenate([sequences[:, :t], candidate[:, None]], axis=1))
            )
            .detach()
            .numpy()
        )
        np.testing.assert_allclose(state.predict(candidate), expected, atol=1e-6)
        state.append(sequences[:, t])


def test_the_hand_written_gradient_is_autograds(small_model):
    model, normaliser = small_model
    reference = copy.deepcopy(model).double()
    prefix = np.random.default_rng(2).uniform(60, 300, size=(3, 7, 10))
    state = IncrementalModel(model, normaliser, batch=3)
    for t in range(7):
        state.append(prefix[:, t])
    candidate = np.random.default_rng(3).uniform(0, 360, size=(3, 10))  # some beyond ±120°: the penalty too
    targets = np.array([15.0, 25.0, 40.0])
    values, gradient = state.value_and_gradient(candidate, targets)
    servo = torch.tensor(candidate, requires_grad=True)
    height = full_sequence_height(reference, normaliser, torch.cat([torch.tensor(prefix), servo[:, None]], dim=1))
    beyond = torch.relu(torch.abs(servo - 180) - 120)
    total = (height - torch.tensor(targets)) ** 2 + (beyond**2).sum(dim=1)
    total.sum().backward()
    np.testing.assert_allclose(values, total.detach().numpy(), rtol=1e-9)
    np.testing.assert_allclose(gradient, servo.grad.numpy(), rtol=1e-6, atol=1e-9)


def test_planning_lowers_the_objective_at_every_step_on_average(small_model):
    model, normaliser = small_model
    result = plan(model, normaliser, PlanRequest(target_height_cm=18.0, steps=40, perturb_scale=30.0, seed=4))
    assert np.all(result.final_objective <= result.start_objective + 1e-9)
    assert result.final_objective.mean() < 0.8 * result.start_objective.mean()


def test_scipy_default_finite_differences_on_float32_do_not_move(small_model):
    """Why the naive planner fails on a float32 model: its finite-difference gradient is exactly zero."""
    model, normaliser = small_model

    def f(m: np.ndarray) -> float:
        with torch.no_grad():
            return float(
                (full_sequence_height(model, normaliser, torch.tensor(m[None, None], dtype=torch.float32)) - 15) ** 2
            )

    start = np.full(10, 180.0) + np.random.default_rng(5).uniform(-10, 10, 10)
    result = minimize(f, start, method="TNC", bounds=[(0, 360)] * 10)
    np.testing.assert_array_equal(result.x, start)
    ours = plan(model, normaliser, PlanRequest(target_height_cm=15.0, steps=1, perturb_scale=20, seed=5))
    assert ours.final_objective[0] < ours.start_objective[0]


def test_plans_stay_within_the_limits_and_the_same_seed_gives_the_same_plan(small_model):
    model, normaliser = small_model
    request = PlanRequest(target_height_cm=5.0, steps=30, perturb_scale=200.0, seed=6)
    first, second = plan(model, normaliser, request), plan(model, normaliser, request)
    np.testing.assert_array_equal(first.positions_deg, second.positions_deg)
    assert first.positions_deg.shape == (30, 10) and first.predicted_height_cm.shape == (30,)
    assert np.abs(first.positions_deg).max() <= 120.0 + 1e-9
    other = plan(model, normaliser, PlanRequest(target_height_cm=5.0, steps=30, perturb_scale=200.0, seed=7))
    assert not np.array_equal(first.positions_deg, other.positions_deg)
    assert SERVO_LOW == 60.0 and SERVO_HIGH == 300.0


def test_the_predicted_height_is_the_models_height_for_the_plan(small_model):
    model, normaliser = small_model
    result = plan(model, normaliser, PlanRequest(target_height_cm=20.0, steps=15, seed=8))
    servo = torch.tensor(result.positions_deg[None] + 180.0)
    reference = copy.deepcopy(model).double()
    with torch.no_grad():
        heights = [float(full_sequence_height(reference, normaliser, servo[:, : k + 1])[0]) for k in range(15)]
    np.testing.assert_allclose(result.predicted_height_cm, heights, atol=1e-6)


def test_a_burst_is_planned_together_and_each_plan_improves(small_model):
    model, normaliser = small_model
    requests = [PlanRequest(target_height_cm=h, steps=20, seed=s) for s, h in enumerate([12.0, 20.0, 30.0, 45.0])]
    plans = plan_batch(model, normaliser, requests)
    assert [p.request for p in plans] == requests
    for p in plans:
        assert p.final_objective.mean() < p.start_objective.mean()
    with pytest.raises(ValueError):
        plan_batch(model, normaliser, [PlanRequest(15, steps=3), PlanRequest(15, steps=4)])


def test_the_naive_planner_is_a_working_baseline_on_a_float64_model(small_model):
    model, normaliser = small_model
    result = naive_plan(copy.deepcopy(model).double(), normaliser, PlanRequest(target_height_cm=18.0, steps=5, seed=9))
    assert result.positions_deg.shape == (5, 10)
    assert result.final_objective.mean() <= result.start_objective.mean()


def test_a_step_bound_keeps_every_move_within_reach(small_model):
    model, normaliser = small_model
    request = PlanRequest(target_height_cm=5.0, steps=25, perturb_scale=300.0, seed=11, max_step_deg=7.5)
    positions = plan(model, normaliser, request).positions_deg
    assert np.abs(np.diff(np.vstack([np.zeros(10), positions]), axis=0)).max() <= 7.5 + 1e-9
