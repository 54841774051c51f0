import numpy as np
import pytest
from burrowlab.robot.gaits import (
    EpsilonGreedyParams,
    SinusoidParams,
    generate_commands,
    n_samples_for,
    sample_times,
)
from burrowlab.trials.presets import paper_campaign
from pydantic import ValidationError

RATE = 2.53
N = n_samples_for(60, RATE)


def test_sixty_seconds_at_paper_rate():
    assert N == 152


def test_sinusoid_yaw_follows_the_paper_formula_at_recorded_times():
    amplitude, frequency = 40.0, 0.2
    commands = generate_commands(
        "sinusoid", {"amplitude_deg": amplitude, "frequency_hz": frequency}, seed=5, n_samples=N, rate_hz=RATE
    )
    t = sample_times(N, RATE)
    for i in range(5):
        expected = amplitude * np.sin(2 * np.pi * frequency * t + i / (5 * frequency))
        np.testing.assert_allclose(commands[:, i], expected, atol=1e-12)
    np.testing.assert_array_equal(commands[:, 5:], 0.0)


def test_sinusoid_with_pitch_noise_draws_pitch_only():
    commands = generate_commands("sinusoid", {"pitch_sigma_deg": 15}, seed=1, n_samples=5000, rate_hz=RATE)
    assert np.std(commands[:, 5:]) == pytest.approx(15.0, rel=0.05)
    t = sample_times(5000, RATE)
    np.testing.assert_allclose(commands[:, 0], 30 * np.sin(2 * np.pi * 0.2 * t), atol=1e-12)


def test_random_gait_is_normal_with_sigma_then_clipped():
    commands = generate_commands("random", {"sigma_deg": 50}, seed=2, n_samples=20000, rate_hz=RATE)
    assert abs(commands.mean()) < 1.0
    assert np.std(commands) == pytest.approx(50.0, rel=0.03)
    wide = generate_commands("random", {"sigma_deg": 200}, seed=2, n_samples=2000, rate_hz=RATE)
    assert wide.max() == 120.0 and wide.min() == -120.0


def test_epsilon_greedy_explores_with_probability_epsilon():
    params = EpsilonGreedyParams(epsilon=0.3, sigma_deg=30)
    n = 20000
    commands = generate_commands("epsilon_greedy", params, seed=4, n_samples=n, rate_hz=RATE)
    t = sample_times(n, RATE)
    wave = 30 * np.sin(2 * np.pi * 0.2 * t[:, None] + np.arange(5) / (5 * 0.2))
    on_wave = np.all(np.isclose(commands[:, :5], wave), axis=1)
    assert 1 - on_wave.mean() == pytest.approx(0.3, abs=0.015)
    assert np.std(commands[:, 5:]) == pytest.approx(30.0, rel=0.05)
    assert np.std(commands[~on_wave, :5]) == pytest.approx(30.0, rel=0.05)


@pytest.mark.parametrize("epsilon", [0.0, 1.0])
def test_epsilon_extremes(epsilon):
    commands = generate_commands("epsilon_greedy", {"epsilon": epsilon}, seed=0, n_samples=300, rate_hz=RATE)
    t = sample_times(300, RATE)
    on_wave = np.isclose(commands[:, 0], 30 * np.sin(2 * np.pi * 0.2 * t))
    assert on_wave.all() if epsilon == 0 else not on_wave.any()


@pytest.mark.parametrize("strategy", ["random", "sinusoid", "epsilon_greedy"])
def test_same_seed_same_commands_other_seed_other_commands(strategy):
    params = {"pitch_sigma_deg": 10} if strategy == "sinusoid" else {}
    a = generate_commands(strategy, params, seed=11, n_samples=N, rate_hz=RATE)
    b = generate_commands(strategy, params, seed=11, n_samples=N, rate_hz=RATE)
    c = generate_commands(strategy, params, seed=12, n_samples=N, rate_hz=RATE)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.shape == (N, 10) and np.abs(a).max() <= 120


def test_params_reject_bad_values():
    with pytest.raises(ValidationError):
        EpsilonGreedyParams(epsilon=1.5)
    with pytest.raises(ValidationError):
        SinusoidParams(frequency_hz=0)
    with pytest.raises(ValidationError):
        SinusoidParams(amplitude_deg=float("nan"))
    with pytest.raises(ValidationError):
        SinusoidParams.model_validate({"amplitude": 10})


def test_paper_preset_reproduces_the_campaign():
    trials = paper_campaign()
    assert len(trials) == 270
    by_strategy = {s: [t for t in trials if t.strategy == s] for s in ("epsilon_greedy", "sinusoid", "random")}
    assert [len(v) for v in by_strategy.values()] == [180, 60, 30]
    eps = by_strategy["epsilon_greedy"]
    assert sorted({t.params.epsilon for t in eps}) == pytest.approx([0.1 * i for i in range(1, 10)])
    assert sorted({t.params.sigma_deg for t in eps}) == [15.0, 30.0]
    assert sum(t.params.pitch_sigma_deg == 0 for t in by_strategy["sinusoid"]) == 30
    assert all(t.params.amplitude_deg == 30 and t.params.frequency_hz == 0.2 for t in eps)
