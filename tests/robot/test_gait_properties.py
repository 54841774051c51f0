"""Property tests (Hypothesis) of the gait parameters: whatever the schema accepts gives a finite, bounded,
reproducible command sequence; whatever it refuses is a ValidationError, never anything else."""

from __future__ import annotations

import math

import numpy as np
import pytest
from burrowlab.robot.gaits import EpsilonGreedyParams, RandomParams, SinusoidParams, generate_commands
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

degrees = st.floats(0.0, 360.0)
params = st.one_of(
    st.builds(lambda s: ("random", RandomParams(sigma_deg=s)), degrees),
    st.builds(
        lambda a, f, p: ("sinusoid", SinusoidParams(amplitude_deg=a, frequency_hz=f, pitch_sigma_deg=p)),
        st.floats(0.0, 120.0),
        st.floats(1e-6, 10.0),
        degrees,
    ),
    st.builds(
        lambda e, s, a, f: (
            "epsilon_greedy",
            EpsilonGreedyParams(epsilon=e, sigma_deg=s, amplitude_deg=a, frequency_hz=f),
        ),
        st.floats(0.0, 1.0),
        degrees,
        st.floats(0.0, 120.0),
        st.floats(1e-6, 10.0),
    ),
)


@settings(max_examples=80, deadline=None)
@given(params, st.integers(0, 2**32 - 1), st.integers(1, 400), st.floats(0.01, 100.0))
def test_accepted_parameters_give_finite_bounded_reproducible_commands(strategy_params, seed, n_samples, rate_hz):
    strategy, gait = strategy_params
    commands = generate_commands(strategy, gait, seed=seed, n_samples=n_samples, rate_hz=rate_hz)
    assert commands.shape == (n_samples, 10)
    assert np.all(np.isfinite(commands)) and np.all(np.abs(commands) <= 120.0)
    again = generate_commands(strategy, gait.model_dump(), seed=seed, n_samples=n_samples, rate_hz=rate_hz)
    assert np.array_equal(commands, again)


anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(), st.text(max_size=5), st.none(), st.booleans()
)


@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from([RandomParams, SinusoidParams, EpsilonGreedyParams]),
    st.dictionaries(
        st.sampled_from(["sigma_deg", "amplitude_deg", "frequency_hz", "pitch_sigma_deg", "epsilon", "other"]),
        anything,
        max_size=4,
    ),
)
def test_any_input_is_accepted_within_bounds_or_refused_with_a_validation_error(model, raw):
    try:
        parsed = model.model_validate(raw)
    except ValidationError:
        return
    for name, value in parsed.model_dump().items():
        assert math.isfinite(value), name
        field = model.model_fields[name]
        bounds = {type(m).__name__: m for m in field.metadata}
        if "Ge" in bounds:
            assert value >= bounds["Ge"].ge
        if "Le" in bounds:
            assert value <= bounds["Le"].le
        if "Gt" in bounds:
            assert value > bounds["Gt"].gt


@pytest.mark.parametrize("bad", [{"sigma_deg": -1}, {"sigma_deg": float("nan")}, {"sigma_deg": 361}])
def test_the_bounds_are_really_checked(bad):
    with pytest.raises(ValidationError):
        RandomParams.model_validate(bad)
