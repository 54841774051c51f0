"""A lab's load on one server, on loopback: 50 browsers' worth of clients while the robot runs and plans queue.

Set-up (not timed): a server on the instant simulator fills its database with 45,000 samples (45 random trials of
100 s at 10 Hz) and trains a small model; then the same data directory is served with the simulator at real time
and auth on (every request carries a token, as on a lab network).

Baseline: one 50 Hz trial alone. Load: the same trial while
  - 64 plan requests are queued at once (64 `POST /api/plans`, run by the Dask workers), and
  - 50 concurrent clients read: each lists trials, reads one, looks at the queue, in a loop, and downloads the whole
    45,000-sample CSV once.
Prints requests/s, p50/p99 latency per kind of request, errors (must be 0), and the runner's achieved sample rate
against its target and against the baseline (must hold within 2 %).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import httpx
import numpy as np

CLIENTS, PLANS, RATE_HZ, DURATION_S = 50, 64, 50.0, 30.0
DATASET_TRIALS, DATASET_DURATION_S, DATASET_RATE_HZ = 45, 100.0, 10.0  # 45,000 samples


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(data: Path, port: int, **env: str) -> subprocess.Popen:
    environment = {
        **os.environ,
        "BURROWLAB_DATA_DIR": str(data),
        "BURROWLAB_PORT": str(port),
        "BURROWLAB_VISER": "false",
        **env,
    }
    server = subprocess.Popen(
        [sys.executable, "-m", "burrowlab", "serve"],
        env=environment,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    for _ in range(600):
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return server
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise RuntimeError("the server did not start")


def stop(server: subprocess.Popen) -> None:
    server.send_signal(signal.SIGTERM)
    try:
        server.wait(60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(server.pid, signal.SIGKILL)


def wait(predicate, timeout_s: float = 600.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError("gave up waiting")
        time.sleep(0.2)


def token(data: Path, scope: str) -> str:
    created = subprocess.run(
        [sys.executable, "-m", "burrowlab", "token", "create", "--scope", scope, "--name", f"load-{scope}"],
        env={**os.environ, "BURROWLAB_DATA_DIR": str(data)},
        capture_output=True,
        text=True,
        check=True,
    )
    return created.stdout.strip().splitlines()[-1]


def prepare(data: Path) -> None:
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    server = serve(data, port, BURROWLAB_SIM_SPEED="0")
    try:
        body = {
            "strategy": "random",
            "name": "load dataset",
            "count": DATASET_TRIALS,
            "duration_s": DATASET_DURATION_S,
            "rate_hz": DATASET_RATE_HZ,
        }
        ids = httpx.post(f"{base}/api/batches", json=body).json()["trial_ids"]
        wait(lambda: httpx.get(f"{base}/api/trials/{ids[-1]}").json()["status"] == "succeeded")
        model = httpx.post(f"{base}/api/models", json={"epochs": 3}).json()
        wait(lambda: httpx.get(f"{base}/api/models/{model['model_id']}").json()["status"] == "ready")
        httpx.post(f"{base}/api/models/{model['model_id']}/alias", json={"alias": "champion"}).raise_for_status()
    finally:
        stop(server)


def run_trial(client: httpx.Client) -> int:
    body = {"strategy": "random", "count": 1, "rate_hz": RATE_HZ, "duration_s": DURATION_S}
    response = client.post("/api/batches", json=body)
    response.raise_for_status()
    trial_id = response.json()["trial_ids"][0]
    wait(lambda: client.get(f"/api/trials/{trial_id}").json()["status"] not in ("queued", "running"))
    return trial_id


def achieved_rate(client: httpx.Client, trial_id: int) -> float:
    trial = client.get(f"/api/trials/{trial_id}").json()
    assert trial["status"] == "succeeded", trial
    started = np.datetime64(trial["started_at"].rstrip("Z"))
    finished = np.datetime64(trial["finished_at"].rstrip("Z"))
    return trial["n_samples"] / ((finished - started) / np.timedelta64(1, "s"))


class Stats:
    def __init__(self) -> None:
        self.latencies: dict[str, list[float]] = defaultdict(list)
        self.errors: list[str] = []
        self.csv_rows: list[int] = []

    async def timed(self, kind: str, call) -> httpx.Response | None:
        start = time.perf_counter()
        try:
            response = await call()
        except httpx.HTTPError as error:
            self.errors.append(f"{kind}: {type(error).__name__}: {error}")
            return None
        self.latencies[kind].append(time.perf_counter() - start)
        if response.status_code >= 400:
            self.errors.append(f"{kind}: HTTP {response.status_code} {response.text[:200]}")
        return response


async def reader(base: str, headers: dict, stop_at: float, trial_ids: list[int], stats: Stats, seed: int) -> None:
    rng = random.Random(seed)
    limits = httpx.Limits(max_connections=2)
    async with httpx.AsyncClient(base_url=base, headers=headers, timeout=120, limits=limits) as client:
        download_at = time.monotonic() + rng.uniform(0, DURATION_S * 0.6)
        downloaded = False
        while time.monotonic() < stop_at:
            if not downloaded and time.monotonic() >= download_at:
                downloaded = True
                response = await stats.timed(
                    "GET /api/datasets/samples.csv", lambda: client.get("/api/datasets/samples.csv")
                )
                if response is not None and response.status_code == 200:
                    stats.csv_rows.append(response.text.count("\n") - 1)
                continue
            await stats.timed("GET /api/trials", lambda: client.get("/api/trials", params={"limit": 50}))
            url = f"/api/trials/{rng.choice(trial_ids)}"
            await stats.timed("GET /api/trials/{id}", lambda url=url: client.get(url))
            await stats.timed("GET /api/queue", lambda: client.get("/api/queue"))
            await asyncio.sleep(rng.uniform(0.05, 0.25))  # a browser polls; it does not spin


async def plan_burst(base: str, headers: dict, stats: Stats) -> list[int]:
    async with httpx.AsyncClient(base_url=base, headers=headers, timeout=120) as client:
        responses = await asyncio.gather(
            *(
                stats.timed("POST /api/plans", lambda s=s: client.post("/api/plans", json={"seed": s}))
                for s in range(PLANS)
            )
        )
    return [r.json()["plan_id"] for r in responses if r is not None and r.status_code == 202]


async def load(base: str, read: dict, operate: dict, trial_ids: list[int]) -> tuple[Stats, int, list[int], float]:
    stats = Stats()
    with httpx.Client(base_url=base, headers=operate, timeout=60) as sync_client:
        trial = asyncio.create_task(asyncio.to_thread(run_trial, sync_client))
        await asyncio.sleep(0.5)
        started = time.monotonic()
        plans = await plan_burst(base, operate, stats)
        readers = [reader(base, read, started + DURATION_S, trial_ids, stats, seed) for seed in range(CLIENTS)]
        await asyncio.gather(*readers)
        elapsed = time.monotonic() - started
        trial_id = await trial
    return stats, trial_id, plans, elapsed


def percentile_ms(values: list[float], q: float) -> float:
    return float(np.percentile(np.array(values) * 1000, q))


def main() -> None:
    with tempfile.TemporaryDirectory() as directory:
        data = Path(directory)
        t0 = time.monotonic()
        prepare(data)
        read, operate = ({"Authorization": f"Bearer {token(data, s)}"} for s in ("read", "operate"))
        print(
            f"set-up: {DATASET_TRIALS * DATASET_DURATION_S * DATASET_RATE_HZ:,.0f} samples and a model in "
            f"{time.monotonic() - t0:.0f} s"
        )
        port = free_port()
        base = f"http://127.0.0.1:{port}"
        server = serve(data, port, BURROWLAB_SIM_SPEED="1", BURROWLAB_AUTH="on")
        try:
            with httpx.Client(base_url=base, headers=operate, timeout=60) as client:
                trial_ids = [t["id"] for t in client.get("/api/trials", params={"limit": 100}).json()["items"]]
                baseline = achieved_rate(client, run_trial(client))
                stats, trial_id, plans, elapsed = asyncio.run(load(base, read, operate, trial_ids))
                loaded = achieved_rate(client, trial_id)
                t_plans = time.monotonic()
                wait(lambda: all(client.get(f"/api/plans/{p}").json()["status"] in ("ready", "failed") for p in plans))
                statuses = [client.get(f"/api/plans/{p}").json()["status"] for p in plans]
                plans_left_s = time.monotonic() - t_plans
        finally:
            stop(server)

    n_requests = sum(len(v) for v in stats.latencies.values())
    print(
        f"{CLIENTS} clients for {elapsed:.1f} s during one {DURATION_S:g} s trial at {RATE_HZ:g} Hz, "
        f"with {PLANS} plan requests queued at its start (auth on, loopback)"
    )
    rate = n_requests / elapsed
    print(f"  requests: {n_requests} in {elapsed:.1f} s = {rate:.1f} requests/s; errors: {len(stats.errors)}")
    for kind, values in sorted(stats.latencies.items()):
        p50, p99 = percentile_ms(values, 50), percentile_ms(values, 99)
        print(f"  {kind:32s} n={len(values):5d}  p50 {p50:8.1f} ms  p99 {p99:8.1f} ms")
    expected_rows = int(DATASET_TRIALS * DATASET_DURATION_S * DATASET_RATE_HZ)
    full = sum(rows >= expected_rows for rows in stats.csv_rows)
    print(
        f"  CSV downloads: {len(stats.csv_rows)} of {CLIENTS}, {full} with all {expected_rows:,} dataset rows or more"
    )
    print(
        f"  plans: {statuses.count('ready')} of {PLANS} ready ({statuses.count('failed')} failed), the last "
        f"{plans_left_s:.1f} s after the load ended"
    )
    ratio_target, ratio_baseline = loaded / RATE_HZ, loaded / baseline
    print(
        f"  runner rate: {loaded:.2f} Hz under load, {baseline:.2f} Hz alone, target {RATE_HZ:g} Hz "
        f"(ratio to target {ratio_target:.3f}, to baseline {ratio_baseline:.3f})"
    )
    held = abs(ratio_target - 1) <= 0.02 and not stats.errors and full == CLIENTS and statuses.count("ready") == PLANS
    for error in stats.errors[:10]:
        print(f"  error: {error}")
    print(f"load: errors={len(stats.errors)} rate_ratio={ratio_target:.3f} {'PASS' if held else 'FAIL'}")
    sys.exit(0 if held else 1)


if __name__ == "__main__":
    main()
