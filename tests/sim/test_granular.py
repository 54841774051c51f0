"""The simulator's qualitative behaviour over a few seeds, and its determinism."""

import numpy as np
import pytest
from burrowlab.robot.gaits import generate_commands, n_samples_for, sample_times
from burrowlab.robot.seeding import trial_streams
from burrowlab.sim import Bed, BurrowSim, SimParams, simulate

RATE = 2.53
N = n_samples_for(60, RATE)
SEEDS = range(6)


def run_trial(commands: np.ndarray, seed: int) -> np.ndarray:
    """Middle-sensor heights, one per sample, as the runner would record them."""
    return simulate(commands, seed=seed, rate_hz=RATE)[:, 1]


def fold_with_wriggle() -> np.ndarray:
    """DESIGN.md's deepest reference gait: pitch folded to ±110° alternately, with a small yaw wriggle."""
    t = sample_times(N, RATE)
    commands = np.zeros((N, 10))
    commands[:, 5:] = 110.0 * np.array([1, -1, 1, -1, 1])
    commands[:, :5] = 20.0 * np.sin(2 * np.pi * 0.5 * t[:, None] + np.arange(5))
    return commands


def final_heights(make_commands) -> np.ndarray:
    return np.array([run_trial(make_commands(seed), seed)[-1] for seed in SEEDS])


@pytest.fixture(scope="module")
def outcomes() -> dict[str, np.ndarray]:
    return {
        "still": final_heights(lambda s: np.zeros((N, 10))),
        "random": final_heights(lambda s: generate_commands("random", {}, seed=s, n_samples=N, rate_hz=RATE)),
        "sinusoid": final_heights(lambda s: generate_commands("sinusoid", {}, seed=s, n_samples=N, rate_hz=RATE)),
        "fold": final_heights(lambda s: fold_with_wriggle()),
    }


def test_a_still_robot_stays_near_the_surface(outcomes):
    # It settles under its own weight (the prototype saw 46.6 ± 2.6 cm on a 61 cm bed) and no further.
    assert 38 < outcomes["still"].mean() < 55
    assert outcomes["still"].mean() > outcomes["random"].mean() + 5


def test_random_gaits_end_shallower_than_sinusoids(outcomes):
    assert outcomes["random"].mean() > outcomes["sinusoid"].mean() + 2


def test_the_fold_beats_both(outcomes):
    assert outcomes["fold"].mean() < outcomes["sinusoid"].mean() - 3
    assert outcomes["fold"].max() < outcomes["random"].min()


def test_heights_stay_inside_the_bed(outcomes):
    for heights in outcomes.values():
        assert np.all((heights > 0) & (heights < 62))


def test_same_seed_same_trial():
    commands = generate_commands("epsilon_greedy", {}, seed=3, n_samples=40, rate_hz=RATE)
    np.testing.assert_array_equal(run_trial(commands, 3), run_trial(commands, 3))


def test_the_bed_varies_from_trial_to_trial():
    still = np.zeros((40, 10))
    assert not np.allclose(run_trial(still, 1), run_trial(still, 2))
    beds = [Bed.draw(SimParams(), trial_streams(s).bed) for s in (1, 2)]
    assert beds[0].zeta != beds[1].zeta


def test_servos_move_at_finite_speed_towards_a_clipped_goal():
    streams = trial_streams(0)
    sim = BurrowSim(bed=Bed.draw(SimParams(), streams.bed), noise=streams.noise)
    goal = np.zeros(10)
    goal[0] = 200.0  # beyond the limit
    sim.set_goal(goal)
    sim.advance_to(0.1)
    expected = np.degrees(SimParams().servo_speed_rad_s * 0.1)
    assert sim.read().joints_deg[0] == pytest.approx(expected)
    sim.advance_to(5.0)
    assert sim.read().joints_deg[0] == pytest.approx(120.0)


def test_magnetometers_follow_the_paper_fit_with_noise():
    streams = trial_streams(0)
    sim = BurrowSim(bed=Bed.draw(SimParams(), streams.bed), noise=streams.noise)
    sim.set_goal(np.radians(np.zeros(10)))
    sim.advance_to(10.0)
    reading = sim.read()
    norms = np.linalg.norm(reading.fields_ut, axis=1)
    np.testing.assert_allclose(norms, 8333.0 / reading.sensor_heights_cm, atol=3.0)
    assert np.linalg.norm(reading.quaternion_wxyz) == pytest.approx(1.0)
    assert np.linalg.norm(reading.accel_m_s2) == pytest.approx(9.81, abs=0.5)
