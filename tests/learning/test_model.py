"""The model, the dataset and a small training run, without Dask or a database."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from burrowlab.learning.config import HeightModelConfig
from burrowlab.learning.dataset import Normaliser, TrialData, split_by_trial, to_tensors
from burrowlab.learning.model import HeightModel
from burrowlab.learning.training import load_weights, train_height_model
from burrowlab.robot.gaits import generate_commands, n_samples_for
from burrowlab.sim import simulate


def simulated_trials(n: int, seconds: float = 30, rate: float = 2.53) -> TrialData:
    steps = n_samples_for(seconds, rate)
    inputs, heights, strategies = [], [], []
    for seed in range(n):
        strategy = ("random", "sinusoid", "epsilon_greedy")[seed % 3]
        commands = generate_commands(strategy, {}, seed=seed, n_samples=steps, rate_hz=rate)
        inputs.append(commands)
        heights.append(simulate(commands, seed=seed, rate_hz=rate)[:, 1])
        strategies.append(strategy)
    return TrialData(list(range(1, n + 1)), strategies, inputs, heights)


def test_the_model_maps_a_sequence_to_one_height_per_step():
    model = HeightModel(HeightModelConfig(conv_channels=8, lstm_hidden=16)).eval()
    assert model(torch.randn(3, 40, 10)).shape == (3, 40)


def test_the_model_is_causal():
    model = HeightModel(HeightModelConfig(kernel_size=5, pool_size=3)).eval()
    x = torch.randn(2, 30, 10)
    changed = x.clone()
    changed[:, 20:] += 5.0
    with torch.no_grad():
        before, after = model(x), model(changed)
    torch.testing.assert_close(before[:, :20], after[:, :20])
    assert not torch.allclose(before[:, 20:], after[:, 20:])


def test_split_is_by_trial_seeded_and_disjoint():
    train, val = split_by_trial(10, 0.2, seed=3)
    assert len(val) == 2 and len(train) == 8 and not set(train) & set(val)
    np.testing.assert_array_equal(split_by_trial(10, 0.2, seed=3)[1], val)
    assert not np.array_equal(split_by_trial(10, 0.2, seed=4)[1], val)
    with pytest.raises(ValueError):
        split_by_trial(1, 0.2, seed=0)


def test_normalisation_comes_from_the_training_split_only():
    data = TrialData(
        [1, 2], ["random", "random"], [np.zeros((5, 10)), np.full((5, 10), 100.0)], [np.ones(5), np.full(5, 50.0)]
    )
    normaliser = Normaliser.fit(data.subset(np.array([0])))
    assert normaliser.height_mean == 1.0 and np.all(normaliser.input_mean == 0.0)
    tensors = to_tensors(data, normaliser)
    assert tensors.mask.all() and float(tensors.targets[1, 0]) == pytest.approx(49.0 / 1e-6)


def test_trials_of_different_lengths_are_padded_and_masked():
    data = TrialData([1, 2], ["random"] * 2, [np.ones((3, 10)), np.ones((6, 10))], [np.ones(3), np.ones(6)])
    tensors = to_tensors(data, Normaliser.fit(data))
    assert tensors.inputs.shape == (2, 6, 10) and tensors.mask.sum().item() == 9


def test_a_small_training_run_learns_and_its_weights_reload():
    data = simulated_trials(10)
    config = HeightModelConfig(conv_channels=16, lstm_hidden=32, validation_fraction=0.3, batch_size=4)
    result = train_height_model(data, config=config, epochs=40, seed=0)
    curve = result.curve["val_loss"]
    assert min(curve) < 0.5 * curve[0], curve  # validation loss falls
    assert result.validation_rmse_cm < result.height_sd_cm
    assert set(result.validation_trial_ids).isdisjoint(result.train_trial_ids)
    model, normaliser = load_weights(result.weights)
    val = data.subset(np.array([data.trial_ids.index(i) for i in result.validation_trial_ids]))
    tensors = to_tensors(val, normaliser)
    with torch.no_grad():
        predicted = normaliser.heights_cm(model(tensors.inputs).numpy())
    rmse = np.sqrt(np.mean((predicted - np.stack(val.heights)) ** 2))
    assert rmse == pytest.approx(result.validation_rmse_cm, rel=1e-4)


def test_the_digest_depends_on_trials_and_sample_counts():
    data = simulated_trials(2, seconds=2)
    same = TrialData(data.trial_ids[::-1], data.strategies[::-1], data.inputs[::-1], data.heights[::-1])
    assert data.digest() == same.digest()
    shorter = TrialData(data.trial_ids, data.strategies, [x[:-1] for x in data.inputs], [y[:-1] for y in data.heights])
    assert shorter.digest() != data.digest()


def test_held_out_trials_are_predicted_well_below_the_spread_of_heights():
    data = simulated_trials(30, seconds=60)
    result = train_height_model(data, config=HeightModelConfig(validation_fraction=0.2), epochs=80, seed=1)
    assert result.validation_rmse_cm < 0.7 * result.height_sd_cm, (result.validation_rmse_cm, result.height_sd_cm)
