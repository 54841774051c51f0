"""The paper's three gait generators (DESIGN.md section 2), seeded and reproducible.

Each generator returns the whole command sequence of a trial up front, shape (n_samples, 10), joint degrees in
``MOTOR_NAMES`` order, clipped to ±120°. Sample k is computed at t_k = k / rate_hz. Parameters are pydantic
models so their defaults and ranges are stated once, here, and the API publishes them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from burrowlab.robot.body import N_MOTORS, N_SEGMENTS, PITCH, YAW, clip_joint
from burrowlab.robot.seeding import trial_streams

GaitStrategy = Literal["random", "sinusoid", "epsilon_greedy"]
STRATEGIES: tuple[GaitStrategy, ...] = ("random", "sinusoid", "epsilon_greedy")
# A trial's strategy: one of the gaits above, or a planned sequence played back.
TrialStrategy = Literal["random", "sinusoid", "epsilon_greedy", "plan"]

Degrees = Annotated[float, Field(ge=0.0, le=360.0)]
Amplitude = Annotated[float, Field(ge=0.0, le=120.0, description="yaw amplitude A, degrees")]
Frequency = Annotated[float, Field(gt=0.0, le=10.0, description="wave frequency f, Hz")]


class GaitParams(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class RandomParams(GaitParams):
    """Every motor, every sample: θ ~ N(0°, σ)."""

    sigma_deg: Degrees = Field(50.0, description="standard deviation σ of every motor, degrees")


class SinusoidParams(GaitParams):
    """Yaw θ_i(t) = A sin(2πft + i/(5f)); pitch 0, or N(0°, pitch σ) every sample when pitch σ > 0."""

    amplitude_deg: Amplitude = 30.0
    frequency_hz: Frequency = 0.2
    pitch_sigma_deg: Degrees = Field(0.0, description="σ of the pitch motors; 0 keeps pitch straight")


class EpsilonGreedyParams(GaitParams):
    """Each sample, with probability ε the yaw motors leave the sinusoid for N(0°, σ); pitch ~ N(0°, σ)."""

    epsilon: float = Field(0.5, ge=0.0, le=1.0, description="probability of an exploratory sample")
    sigma_deg: Degrees = Field(15.0, description="σ of exploratory yaw and of pitch, degrees")
    amplitude_deg: Amplitude = 30.0
    frequency_hz: Frequency = 0.2


class PlanParams(GaitParams):
    """Play a planned sequence back: row k is sample k's command (joint degrees); the last row is held after it."""

    plan_id: int = Field(ge=1, le=2**63 - 1)
    positions_deg: list[Annotated[list[float], Field(min_length=10, max_length=10)]] = Field(min_length=1)


PARAMS_MODELS: dict[GaitStrategy, type[GaitParams]] = {
    "random": RandomParams,
    "sinusoid": SinusoidParams,
    "epsilon_greedy": EpsilonGreedyParams,
}


def sample_times(n_samples: int, rate_hz: float) -> np.ndarray:
    return np.arange(n_samples) / rate_hz


def sinusoid_yaw(t: np.ndarray, amplitude_deg: float, frequency_hz: float) -> np.ndarray:
    """(len(t), 5) yaw angles of the travelling wave; phase of motor i is i/(5f) rad, as the paper writes it."""
    phase = np.arange(N_SEGMENTS) / (5.0 * frequency_hz)
    return amplitude_deg * np.sin(2.0 * np.pi * frequency_hz * t[:, None] + phase[None, :])


def random_gait(params: RandomParams, rng: np.random.Generator, t: np.ndarray) -> np.ndarray:
    return rng.normal(0.0, params.sigma_deg, size=(t.size, N_MOTORS))


def sinusoid_gait(params: SinusoidParams, rng: np.random.Generator, t: np.ndarray) -> np.ndarray:
    commands = np.zeros((t.size, N_MOTORS))
    commands[:, YAW] = sinusoid_yaw(t, params.amplitude_deg, params.frequency_hz)
    if params.pitch_sigma_deg > 0:
        commands[:, PITCH] = rng.normal(0.0, params.pitch_sigma_deg, size=(t.size, N_SEGMENTS))
    return commands


def epsilon_greedy_gait(params: EpsilonGreedyParams, rng: np.random.Generator, t: np.ndarray) -> np.ndarray:
    commands = np.zeros((t.size, N_MOTORS))
    explore = rng.random(t.size) < params.epsilon
    random_yaw = rng.normal(0.0, params.sigma_deg, size=(t.size, N_SEGMENTS))
    wave = sinusoid_yaw(t, params.amplitude_deg, params.frequency_hz)
    commands[:, YAW] = np.where(explore[:, None], random_yaw, wave)
    commands[:, PITCH] = rng.normal(0.0, params.sigma_deg, size=(t.size, N_SEGMENTS))
    return commands


def plan_gait(params: PlanParams, rng: np.random.Generator, t: np.ndarray) -> np.ndarray:
    positions = np.asarray(params.positions_deg, dtype=float)
    return positions[np.minimum(np.arange(t.size), len(positions) - 1)]


_GENERATORS: dict[TrialStrategy, Callable[[Any, np.random.Generator, np.ndarray], np.ndarray]] = {
    "plan": plan_gait,
    "random": random_gait,
    "sinusoid": sinusoid_gait,
    "epsilon_greedy": epsilon_greedy_gait,
}


def parse_params(strategy: TrialStrategy, params: dict | GaitParams | None) -> GaitParams:
    model = PlanParams if strategy == "plan" else PARAMS_MODELS[strategy]
    if isinstance(params, model):
        return params
    return model.model_validate(params or {})


def generate_commands(
    strategy: TrialStrategy, params: dict | GaitParams | None, *, seed: int, n_samples: int, rate_hz: float
) -> np.ndarray:
    """The trial's full command sequence: (n_samples, 10) joint degrees, clipped to ±120°."""
    typed = parse_params(strategy, params)
    t = sample_times(n_samples, rate_hz)
    raw = _GENERATORS[strategy](typed, trial_streams(seed).gait, t)
    return clip_joint(raw)


def n_samples_for(duration_s: float, rate_hz: float) -> int:
    return max(1, round(duration_s * rate_hz))
