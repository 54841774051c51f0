import numpy as np
import pytest
from burrowlab.robot.sensing import PAPER_K, field_norm_for_height, fit_k, height_from_field


def test_height_is_k_over_field_norm():
    assert height_from_field(np.array([0.0, 0.0, -8333 / 20]), PAPER_K) == pytest.approx(20.0)
    assert height_from_field(np.array([300.0, 400.0, 0.0]), 1000.0) == pytest.approx(2.0)


def test_height_field_round_trip_for_any_direction():
    rng = np.random.default_rng(0)
    heights = rng.uniform(1, 60, size=50)
    directions = rng.normal(size=(50, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    fields = directions * field_norm_for_height(heights)[:, None]
    np.testing.assert_allclose(height_from_field(fields), heights)


def test_zero_field_gives_a_finite_height():
    assert np.isfinite(height_from_field(np.zeros(3)))


def test_fit_recovers_k_exactly_from_clean_points():
    heights = np.array([10.0, 20, 30, 45, 60])
    fit = fit_k(7000.0 / heights, heights)
    assert fit.k == pytest.approx(7000.0)
    assert fit.rmse_cm == pytest.approx(0.0, abs=1e-9)
    assert fit.n_points == 5


def test_fit_is_the_least_squares_solution():
    rng = np.random.default_rng(3)
    heights = rng.uniform(5, 60, 200)
    norms = PAPER_K / heights * rng.normal(1, 0.05, 200)
    fit = fit_k(norms, heights)
    residual = lambda k: np.sum((heights - k / norms) ** 2)  # noqa: E731
    assert residual(fit.k) < residual(fit.k * 1.001) and residual(fit.k) < residual(fit.k * 0.999)
    assert fit.k == pytest.approx(PAPER_K, rel=0.02)


@pytest.mark.parametrize(
    ("norms", "heights"),
    [([100.0], [10.0]), ([100.0, -5], [10.0, 20]), ([100.0, 200], [10.0, np.nan]), ([1.0, 2, 3], [1.0, 2])],
)
def test_fit_rejects_bad_points(norms, heights):
    with pytest.raises(ValueError):
        fit_k(np.array(norms), np.array(heights))
