"""The paper's planner (Algorithm 1): build a motor sequence, one step at a time, that the height model predicts
will take the middle sensor to a target height.

For step k = 1..N: start from m_start = p_prev + U(−0.5, 0.5)·perturb_scale (servo degrees, per motor), minimise

    f(m) = (ŷ(prefix + m) − H_target)² + λ·Σ max(0, |m − 180| − 120)²

with ``scipy.optimize.minimize(method="TNC")`` over m ∈ [0, 360]¹⁰, where ŷ is the model's predicted height
(cm) after appending m; clip the result to ±120° (servo 60..300) and append it. The distance is the squared error:
smooth, so truncated Newton's derivatives exist everywhere, and its minimiser is the minimiser of |ŷ − H|.

Three things make it fast without changing what is optimised:

* **exact gradients** from torch autograd (``jac=True``) instead of finite differences; a float32 model with
  scipy's default finite-difference step sees no change at all, so the naive planner's gradient is zero and it
  returns its random start (``naive_plan`` keeps that behaviour, for the benchmark);
* **incremental evaluation**: the LSTM state of the prefix is carried forward, and the causal conv/max-pool
  front end keeps only its short window of recent inputs, so each evaluation runs one time step, not the sequence;
* **batching**: a burst of requests is optimised together, one TNC over the stacked candidates of every plan
  (the objective is a sum of independent terms), each evaluation one batched step of the model.

Pure: a model in, a plan out. No database, web or hardware imports.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import torch
from scipy.optimize import minimize

from burrowlab.learning.dataset import Normaliser
from burrowlab.learning.model import HeightModel
from burrowlab.planning.spec import PlanRequest

__all__ = ["IncrementalModel", "Plan", "PlanRequest", "naive_plan", "plan", "plan_batch"]

SERVO_OFFSET = 180.0
LIMIT = 120.0
SERVO_LOW, SERVO_HIGH = SERVO_OFFSET - LIMIT, SERVO_OFFSET + LIMIT
PENALTY_WEIGHT = 1.0  # cm² per degree² beyond ±120°
N_MOTORS = 10

Method = Literal["paper_tnc"]


@dataclass
class Plan:
    positions_deg: np.ndarray  # (steps, 10) joint degrees, 0 = straight, within ±120
    predicted_height_cm: np.ndarray  # (steps,) the model's height after each step
    start_objective: np.ndarray  # (steps,) f at each step's random start
    final_objective: np.ndarray  # (steps,) f at each step's optimum
    seconds: float = 0.0
    evaluations: int = 0
    request: PlanRequest | None = field(default=None, repr=False)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))


def penalty(servo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """λ·Σ max(0, |m − 180| − 120)² per row, and its gradient."""
    offset = servo - SERVO_OFFSET
    beyond = np.maximum(0.0, np.abs(offset) - LIMIT)
    return PENALTY_WEIGHT * (beyond**2).sum(axis=-1), 2.0 * PENALTY_WEIGHT * beyond * np.sign(offset)


class IncrementalModel:
    """The height model stepped one command at a time for a batch of sequences, in float64 numpy.

    Keeps, per sequence, the last ``kernel_size − 1`` normalised inputs, the last ``pool_size − 1`` conv outputs
    and each LSTM layer's (h, c). ``prepare`` folds everything that does not depend on the next command into
    constants (the conv over earlier inputs, the max over earlier conv outputs, each layer's recurrent term), so
    one evaluation of a candidate, value and exact gradient, is a handful of small matrix products written out
    by hand (tests check them against autograd and against the whole-sequence model). ``append`` makes the chosen
    command part of the prefix.
    """

    def __init__(self, model: HeightModel, normaliser: Normaliser, batch: int) -> None:
        c = model.config
        weight = model.conv.weight.detach().double().numpy()  # (channels, 10, kernel)
        self.conv_last = weight[:, :, -1]
        self.conv_earlier = weight[:, :, :-1]
        self.conv_bias = model.conv.bias.detach().double().numpy()
        self.layers = []
        for k in range(c.lstm_layers):
            w_ih = getattr(model.lstm, f"weight_ih_l{k}").detach().double().numpy()
            w_hh = getattr(model.lstm, f"weight_hh_l{k}").detach().double().numpy()
            bias = (getattr(model.lstm, f"bias_ih_l{k}") + getattr(model.lstm, f"bias_hh_l{k}")).detach().double()
            self.layers.append((w_ih, w_hh, bias.numpy()))
        self.head_weight = model.head.weight.detach().double().numpy()[0]
        self.head_bias = float(model.head.bias.detach()[0])
        self.mean, self.std = np.asarray(normaliser.input_mean, float), np.asarray(normaliser.input_std, float)
        self.height_mean, self.height_std = normaliser.height_mean, normaliser.height_std
        self.inputs = np.zeros((batch, c.kernel_size - 1, N_MOTORS))
        self.conv_out = np.full((batch, c.pool_size - 1, c.conv_channels), -np.inf)
        self.h = [np.zeros((batch, c.lstm_hidden)) for _ in range(c.lstm_layers)]
        self.c = [np.zeros((batch, c.lstm_hidden)) for _ in range(c.lstm_layers)]
        self.prepare()

    def prepare(self) -> None:
        """Fold the prefix into constants for the next step."""
        self._conv_const = self.conv_bias + np.einsum("bjm,cmj->bc", self.inputs, self.conv_earlier)
        self._pool_const = (
            self.conv_out.max(axis=1) if self.conv_out.shape[1] else np.full_like(self._conv_const, -np.inf)
        )
        self._recurrent = [h @ w_hh.T + bias for h, (_, w_hh, bias) in zip(self.h, self.layers, strict=True)]

    def normalise(self, servo: np.ndarray) -> np.ndarray:
        return (servo - SERVO_OFFSET - self.mean) / self.std

    def _forward(self, servo: np.ndarray) -> tuple[np.ndarray, dict]:
        pre_conv = self._conv_const + self.normalise(servo) @ self.conv_last.T
        conv = np.maximum(pre_conv, 0.0)
        layer_input = np.maximum(self._pool_const, conv)
        cache = {"pre_conv": pre_conv, "conv": conv, "cells": []}
        for (w_ih, _, _), recurrent, c_prev in zip(self.layers, self._recurrent, self.c, strict=True):
            z = layer_input @ w_ih.T + recurrent
            i, f, g, o = np.split(z, 4, axis=-1)
            i, f, g, o = _sigmoid(i), _sigmoid(f), np.tanh(g), _sigmoid(o)
            c_new = f * c_prev + i * g
            tanh_c = np.tanh(c_new)
            h_new = o * tanh_c
            cache["cells"].append((i, f, g, o, c_prev, c_new, tanh_c, h_new))
            layer_input = h_new
        height = (layer_input @ self.head_weight + self.head_bias) * self.height_std + self.height_mean
        return height, cache

    def predict(self, servo: np.ndarray) -> np.ndarray:
        """Height (cm) after appending ``servo`` (B, 10) to each prefix."""
        return self._forward(servo)[0]

    def value_and_gradient(self, servo: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per sequence f = (ŷ − target)² + penalty, and ∂f/∂servo (B, 10)."""
        height, cache = self._forward(servo)
        pen, pen_grad = penalty(servo)
        error = height - targets
        d_h = (2.0 * error * self.height_std)[:, None] * self.head_weight[None, :]
        for (w_ih, _, _), (i, f, g, o, c_prev, _c_new, tanh_c, _h) in zip(
            reversed(self.layers), reversed(cache["cells"]), strict=True
        ):
            d_o = d_h * tanh_c
            d_c = d_h * o * (1.0 - tanh_c**2)
            d_z = np.concatenate(
                [d_c * g * i * (1.0 - i), d_c * c_prev * f * (1.0 - f), d_c * i * (1.0 - g**2), d_o * o * (1.0 - o)],
                axis=-1,
            )
            d_h = d_z @ w_ih
        d_conv = d_h * (cache["conv"] >= self._pool_const) * (cache["pre_conv"] > 0.0)
        d_servo = (d_conv @ self.conv_last) / self.std + pen_grad
        return error**2 + pen, d_servo

    def append(self, servo: np.ndarray) -> np.ndarray:
        height, cache = self._forward(servo)
        self.h = [cell[7] for cell in cache["cells"]]
        self.c = [cell[5] for cell in cache["cells"]]
        if self.inputs.shape[1]:
            self.inputs = np.concatenate([self.inputs[:, 1:], self.normalise(servo)[:, None, :]], axis=1)
        if self.conv_out.shape[1]:
            self.conv_out = np.concatenate([self.conv_out[:, 1:], cache["conv"][:, None, :]], axis=1)
        self.prepare()
        return height


def full_sequence_height(model: HeightModel, normaliser: Normaliser, servo_sequence: torch.Tensor) -> torch.Tensor:
    """Height (cm) after the last step of each (B, T, 10) servo sequence, running the whole sequence."""
    dtype = next(model.parameters()).dtype
    mean = torch.as_tensor(normaliser.input_mean, dtype=dtype)
    std = torch.as_tensor(normaliser.input_std, dtype=dtype)
    x = (servo_sequence - SERVO_OFFSET - mean) / std
    return model(x)[:, -1] * normaliser.height_std + normaliser.height_mean


def plan_batch(
    model: HeightModel,
    normaliser: Normaliser,
    requests: Sequence[PlanRequest],
    *,
    max_evaluations_per_step: int | None = None,
    progress=None,  # type: ignore[no-untyped-def]
) -> list[Plan]:
    """Plan several requests together (all must have the same number of steps); one of them is just a plan."""
    if not requests:
        return []
    steps = requests[0].steps
    if any(r.steps != steps for r in requests):
        raise ValueError("requests planned together must have the same number of steps")
    budget = max_evaluations_per_step or max(r.max_evaluations_per_step for r in requests)
    started = time.perf_counter()
    batch = len(requests)
    state = IncrementalModel(model, normaliser, batch)
    targets = np.array([r.target_height_cm for r in requests], dtype=float)
    rngs = [np.random.default_rng(r.seed) for r in requests]
    scales = np.array([r.perturb_scale for r in requests])[:, None]
    previous = np.full((batch, N_MOTORS), SERVO_OFFSET)
    positions = np.empty((batch, steps, N_MOTORS))
    heights = np.empty((batch, steps))
    start_f = np.empty((batch, steps))
    final_f = np.empty((batch, steps))
    evaluations = 0

    def objective(flat: np.ndarray) -> tuple[float, np.ndarray]:
        nonlocal evaluations
        evaluations += 1
        values, gradient = state.value_and_gradient(flat.reshape(batch, N_MOTORS), targets)
        return float(values.sum()), gradient.reshape(-1)

    def per_plan_objective(servo: np.ndarray) -> np.ndarray:
        return state.value_and_gradient(servo, targets)[0]

    reach = np.array([np.inf if r.max_step_deg is None else r.max_step_deg for r in requests])[:, None]
    for k in range(steps):
        low = np.maximum(0.0, previous - reach)
        high = np.minimum(360.0, previous + reach)
        bounds = list(zip(low.reshape(-1), high.reshape(-1), strict=True))
        perturb = np.stack([rng.uniform(-0.5, 0.5, N_MOTORS) for rng in rngs])
        start = np.clip(previous + perturb * scales, low, high)
        start_f[:, k] = per_plan_objective(start)
        result = minimize(
            objective,
            start.reshape(-1),
            jac=True,
            method="TNC",
            bounds=bounds,
            options={"maxfun": budget},
        )
        chosen = np.clip(np.clip(result.x.reshape(batch, N_MOTORS), low, high), SERVO_LOW, SERVO_HIGH)
        final_f[:, k] = per_plan_objective(chosen)
        heights[:, k] = state.append(chosen)
        positions[:, k] = chosen
        previous = chosen
        if progress is not None:
            progress.report((k + 1) / steps, step=f"step {k + 1}/{steps}")
    seconds = time.perf_counter() - started
    return [
        Plan(
            positions_deg=positions[b] - SERVO_OFFSET,
            predicted_height_cm=heights[b],
            start_objective=start_f[b],
            final_objective=final_f[b],
            seconds=seconds / batch,
            evaluations=evaluations,
            request=requests[b],
        )
        for b in range(batch)
    ]


def plan(model: HeightModel, normaliser: Normaliser, request: PlanRequest, **options) -> Plan:  # type: ignore[no-untyped-def]
    return plan_batch(model, normaliser, [request], **options)[0]


def naive_plan(model: HeightModel, normaliser: Normaliser, request: PlanRequest) -> Plan:
    """The paper-faithful baseline: scipy's finite differences, the whole sequence re-run for every evaluation."""
    started = time.perf_counter()
    model = model.eval()
    dtype = next(model.parameters()).dtype
    rng = np.random.default_rng(request.seed)
    previous = np.full(N_MOTORS, SERVO_OFFSET)
    sequence: list[np.ndarray] = []
    heights, start_f, final_f = [], [], []
    evaluations = 0

    def objective(m: np.ndarray) -> float:
        nonlocal evaluations
        evaluations += 1
        with torch.no_grad():
            servo = torch.tensor(np.array([*sequence, m])[None], dtype=dtype)
            height = full_sequence_height(model, normaliser, servo)[0]
            return float((height - request.target_height_cm) ** 2 + penalty(m[None])[0][0])

    for _ in range(request.steps):
        start = np.clip(previous + rng.uniform(-0.5, 0.5, N_MOTORS) * request.perturb_scale, 0.0, 360.0)
        start_f.append(objective(start))
        result = minimize(objective, start, method="TNC", bounds=[(0.0, 360.0)] * N_MOTORS)
        chosen = np.clip(result.x, SERVO_LOW, SERVO_HIGH)
        final_f.append(objective(chosen))
        sequence.append(chosen)
        with torch.no_grad():
            heights.append(
                float(full_sequence_height(model, normaliser, torch.tensor(np.array(sequence)[None], dtype=dtype))[0])
            )
        previous = chosen
    return Plan(
        positions_deg=np.array(sequence) - SERVO_OFFSET,
        predicted_height_cm=np.array(heights),
        start_objective=np.array(start_f),
        final_objective=np.array(final_f),
        seconds=time.perf_counter() - started,
        evaluations=evaluations,
        request=request,
    )
