"""The paper's experiment on the simulator, end to end through the API.

1. the paper's 270-trial campaign (instant simulator); 2. a height model trained on it; 3. ten trials each of
random, sinusoid and ε-greedy gaits and ten executions of one plan to H = 15 cm, all in the same ten beds
(seeds); 4. a learning loop of a few rounds from that model. Prints the mean ± sd of the final middle height and
the hit rate (reached the target within 1 cm) per strategy, and per loop round, and writes the results figure.

    python bench/paper.py [--out out/paper] [--loop-rounds 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from burrowlab.app import create_app
from burrowlab.config import Settings
from burrowlab.planning.loops import hit
from burrowlab.trials import results
from fastapi.testclient import TestClient

TARGET_CM, EVAL_SEED, N_EVAL = 15.0, 90_000, 10


def wait(client: TestClient, path: str, done, timeout_s: float = 1800):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        body = client.get(path).json()
        if done(body):
            return body
        time.sleep(0.5)
    raise TimeoutError(path)


def run_batch(client: TestClient, body: dict) -> list[dict]:
    batch = client.post("/api/batches", json=body).json()
    wait(
        client,
        f"/api/batches/{batch['id']}",
        lambda b: b["status_counts"]["queued"] + b["status_counts"]["running"] == 0,
    )
    return [client.get(f"/api/trials/{i}").json() for i in batch["trial_ids"]]


def summary(name: str, trials: list[dict]) -> str:
    finals = np.array([t["final_height_cm"] for t in trials])
    hits = np.mean([hit(t["min_height_cm"], TARGET_CM) for t in trials])
    return f"  {name:>15}: final middle height {finals.mean():5.1f} ± {finals.std():4.1f} cm, hit rate {hits:4.0%}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", type=Path, default=Path("out/paper"))
    parser.add_argument("--loop-rounds", type=int, default=3)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(data_dir=Path(tmp), sim_speed=0, queue_poll_s=0.02)
        with TestClient(create_app(settings)) as client:
            started = time.monotonic()
            campaign = run_batch(client, {"preset": "paper", "seed": 0})
            print(
                f"campaign: {len(campaign)} trials, {sum(t['n_samples'] for t in campaign)} samples "
                f"({time.monotonic() - started:.0f} s)"
            )
            accepted = client.post("/api/models", json={"epochs": 300, "seed": 0}).json()
            model = wait(client, f"/api/models/{accepted['model_id']}", lambda m: m["status"] != "training")
            client.post(f"/api/models/{model['id']}/alias", json={"alias": "champion"})
            print(
                f"model {model['id']}: validation RMSE {model['validation_rmse_cm']:.2f} cm "
                f"(heights' sd {model['height_sd_cm']:.2f} cm), {model['epochs_run']} epochs"
            )

            evaluation = {
                strategy: run_batch(client, {"strategy": strategy, "count": N_EVAL, "seed": EVAL_SEED})
                for strategy in ("random", "sinusoid", "epsilon_greedy")
            }
            planned = client.post("/api/plans", json={"target_height_cm": TARGET_CM, "seed": 0}).json()
            plan = wait(client, f"/api/plans/{planned['plan_id']}", lambda p: p["status"] != "planning")
            print(
                f"plan {plan['id']}: predicted final height {plan['predicted_height_cm'][-1]:.1f} cm, "
                f"planned in {plan['seconds']:.2f} s"
            )
            executed = client.post(f"/api/plans/{plan['id']}/execute", json={"count": N_EVAL, "seed": EVAL_SEED}).json()
            wait(client, "/api/queue", lambda q: q["queued"] == 0 and q["current_trial_id"] is None)
            evaluation["plan"] = [client.get(f"/api/trials/{i}").json() for i in executed["trial_ids"]]

            print(f"evaluation, {N_EVAL} trials each in the same beds, target {TARGET_CM:g} cm:")
            for strategy, trials in evaluation.items():
                print(summary(strategy, trials))
            curves = []
            for strategy, trials in evaluation.items():
                for trial in trials:
                    samples = client.get(f"/api/trials/{trial['id']}/samples").json()["samples"]
                    curves.append((strategy, np.array([s["height_mid_cm"] for s in samples])))
            results.plot_bands(results.bands(curves), args.out / "paper_results.png", target_cm=TARGET_CM)

            if args.loop_rounds:
                loop = client.post(
                    "/api/loops",
                    json={
                        "target_height_cm": TARGET_CM,
                        "rounds": args.loop_rounds,
                        "executions_per_round": 5,
                        "epochs": 300,
                        "seed": 1,
                    },
                ).json()
                loop = wait(client, f"/api/loops/{loop['id']}", lambda lp: lp["status"] != "running", 3600)
                print(f"learning loop {loop['id']} ({loop['status']}):")
                for entry in loop["history"]:
                    nan = float("nan")
                    predicted, measured = entry.get("predicted_final_cm", nan), entry.get("mean_final_cm", nan)
                    print(
                        f"  round {entry['round']}: predicted final {predicted:.1f} cm, measured final {measured:.1f}"
                        f" cm, hit rate {entry.get('hit_rate', nan):.0%}, model RMSE on the executions "
                        f"{entry.get('model_rmse_cm', nan):.2f} cm"
                    )
    print(f"figure: {args.out / 'paper_results.png'}")


if __name__ == "__main__":
    main()
