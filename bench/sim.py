"""Simulator speed: simulated seconds per CPU second for 60 s trials at 2.53 Hz, against real time.

The issue's budget is 0.5 s of CPU per 60 s trial (a ratio of 120 to real time); the ratio printed is
simulated seconds per CPU second, i.e. how many times faster than real time one core runs the model.
"""

from __future__ import annotations

import time

from burrowlab.hardware.simulated import SimulatedRobot
from burrowlab.robot.gaits import generate_commands, n_samples_for

RATE_HZ, DURATION_S, TRIALS = 2.53, 60.0, 20
BUDGET_CPU_S = 0.5


def run(strategy: str) -> float:
    n = n_samples_for(DURATION_S, RATE_HZ)
    robot = SimulatedRobot(speed=0)
    plans = [generate_commands(strategy, {}, seed=s, n_samples=n, rate_hz=RATE_HZ) for s in range(TRIALS)]
    start = time.process_time()
    for seed, commands in enumerate(plans):
        robot.start_trial(seed=seed, rate_hz=RATE_HZ)
        for k, command in enumerate(commands):
            robot.move(command)
            robot.advance_to((k + 1) / RATE_HZ)
            robot.read()
        robot.end_trial()
    return (time.process_time() - start) / TRIALS


def main() -> None:
    print(f"simulator: {TRIALS} trials of {DURATION_S:g} s at {RATE_HZ} Hz per strategy, CPU time per trial")
    worst = 0.0
    for strategy in ("random", "sinusoid", "epsilon_greedy"):
        cpu = run(strategy)
        worst = max(worst, cpu)
        print(
            f"  {strategy:>15}: {cpu * 1000:7.1f} ms CPU/trial, {DURATION_S / cpu:6.0f} simulated s per CPU s"
            " (ratio to real time)"
        )
    print(
        f"worst case {worst:.3f} s CPU per trial; budget {BUDGET_CPU_S} s -> ratio budget/measured = "
        f"{BUDGET_CPU_S / worst:.2f} ({'within' if worst < BUDGET_CPU_S else 'OVER'} budget)"
    )


if __name__ == "__main__":
    main()
