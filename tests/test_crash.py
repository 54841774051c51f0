"""Kill the server with SIGKILL in the middle of a trial: what was committed survives intact, the trial is marked
interrupted at the next start, and the queue resumes with the next trial."""

from __future__ import annotations

import signal
import sqlite3

import httpx

from tests.conftest import free_port, start_server, stop_server, wait_for


def test_sigkill_during_a_trial_keeps_committed_samples_and_the_queue_resumes(tmp_path):
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    server = start_server(tmp_path, port, BURROWLAB_SIM_SPEED="10", BURROWLAB_FLUSH_INTERVAL_S="0.2")
    try:
        batch = httpx.post(
            f"{base}/api/batches", json={"strategy": "random", "count": 2, "duration_s": 60, "rate_hz": 10}
        ).json()
        first, second = batch["trial_ids"]
        wait_for(lambda: httpx.get(f"{base}/api/trials/{first}").json()["n_samples"] >= 20, timeout_s=30)
        server.send_signal(signal.SIGKILL)
        server.wait(10)
    finally:
        if server.poll() is None:
            server.kill()

    database = tmp_path / "burrowlab.db"
    with sqlite3.connect(database) as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        status, n_samples = connection.execute("SELECT status, n_samples FROM trials WHERE id = ?", (first,)).fetchone()
        seqs = [
            row[0] for row in connection.execute("SELECT seq FROM samples WHERE trial_id = ? ORDER BY seq", (first,))
        ]
    assert status == "running"  # nobody was left to say otherwise
    assert seqs == list(range(len(seqs))) and len(seqs) == n_samples >= 20  # summaries commit with their samples

    restarted = start_server(tmp_path, port, BURROWLAB_SIM_SPEED="0")
    try:
        crashed = httpx.get(f"{base}/api/trials/{first}").json()
        assert crashed["status"] == "failed" and "interrupted" in crashed["exit_reason"]
        assert crashed["n_samples"] == len(seqs)
        samples = httpx.get(f"{base}/api/trials/{first}/samples").json()["samples"]
        assert [s["seq"] for s in samples] == seqs
        wait_for(lambda: httpx.get(f"{base}/api/trials/{second}").json()["status"] == "succeeded", timeout_s=30)
        assert httpx.get(f"{base}/api/trials/{second}").json()["n_samples"] == 600
    finally:
        stop_server(restarted)
