"""Live streaming under load: 20 WebSocket clients on loopback during a 50 Hz simulated trial.

Each sample carries the wall time at which the runner published it; clients record when it arrived. Prints the
median and p99 latency from sample to client, the messages each client missed (gaps), and the runner's achieved
sample rate against its 50 Hz target measured in the same run (the baseline: the same trial with no client).
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import httpx
import numpy as np
import websockets

CLIENTS, RATE_HZ, DURATION_S = 20, 50.0, 20.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def client(url: str, stop: asyncio.Event, latencies: list[float], gaps: list[int]) -> None:
    async with websockets.connect(url, max_size=None) as ws:
        while not stop.is_set():
            try:
                message = json.loads(await asyncio.wait_for(ws.recv(), timeout=0.5))
            except TimeoutError:
                continue
            now = time.time()
            if message["type"] == "gap":
                gaps.append(1)
            if message["type"] == "batch":
                latencies.extend(now - item["wall_time"] for item in message["items"] if item["type"] == "sample")


def achieved_rate(base: str, trial_id: int) -> float:
    trial = httpx.get(f"{base}/api/trials/{trial_id}").json()
    started = np.datetime64(trial["started_at"].rstrip("Z"))
    finished = np.datetime64(trial["finished_at"].rstrip("Z"))
    return trial["n_samples"] / ((finished - started) / np.timedelta64(1, "s"))


def run_trial(base: str) -> int:
    body = {"strategy": "random", "count": 1, "rate_hz": RATE_HZ, "duration_s": DURATION_S}
    trial_id = httpx.post(f"{base}/api/batches", json=body).json()["trial_ids"][0]
    while httpx.get(f"{base}/api/trials/{trial_id}").json()["status"] in ("queued", "running"):
        time.sleep(0.2)
    return trial_id


async def measure(base: str, port: int) -> tuple[list[float], list[int], int]:
    stop, latencies, gaps = asyncio.Event(), [], []
    tasks = [
        asyncio.create_task(client(f"ws://127.0.0.1:{port}/api/live", stop, latencies, gaps)) for _ in range(CLIENTS)
    ]
    await asyncio.sleep(1.0)
    trial_id = await asyncio.to_thread(run_trial, base)
    await asyncio.sleep(0.5)
    stop.set()
    await asyncio.gather(*tasks)
    return latencies, gaps, trial_id


def main() -> None:
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory() as data:
        env = {
            **os.environ,
            "BURROWLAB_DATA_DIR": data,
            "BURROWLAB_PORT": str(port),
            "BURROWLAB_SIM_SPEED": "1",
            "BURROWLAB_VISER": "false",
            "BURROWLAB_DASK_WORKERS": "1",
        }
        server = subprocess.Popen(
            [sys.executable, "-m", "burrowlab", "serve"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        try:
            for _ in range(300):
                try:
                    if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                        break
                except httpx.HTTPError:
                    time.sleep(0.1)
            baseline_rate = achieved_rate(base, run_trial(base))
            latencies, gaps, trial_id = asyncio.run(measure(base, port))
            loaded_rate = achieved_rate(base, trial_id)
        finally:
            server.send_signal(signal.SIGTERM)
            server.wait(30)
    expected = CLIENTS * DURATION_S * RATE_HZ
    ms = np.array(latencies) * 1000
    print(f"{CLIENTS} WebSocket clients, one {DURATION_S:g} s trial at {RATE_HZ:g} Hz on the real-time simulator")
    print(f"  samples received: {len(ms)} of {expected:.0f} ({len(ms) / expected:.1%}), gap messages: {len(gaps)}")
    print(f"  latency sample -> client: median {np.median(ms):.1f} ms, p99 {np.percentile(ms, 99):.1f} ms")
    print(
        f"  runner rate: {loaded_rate:.2f} Hz with clients, {baseline_rate:.2f} Hz without "
        f"(ratio {loaded_rate / baseline_rate:.3f}; target {RATE_HZ:g} Hz)"
    )


if __name__ == "__main__":
    main()
