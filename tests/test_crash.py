"""Kill the server with SIGKILL in the middle of a trial or of a training job: what was committed survives intact,
the trial (or job) is marked interrupted at the next start, and the queue resumes with the next trial."""

from __future__ import annotations

import signal
import sqlite3

import httpx

from tests.conftest import free_port, kill_process_group, start_server, stop_server, wait_for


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
        with sqlite3.connect(tmp_path / "burrowlab.db") as connection:  # what had been committed just before
            committed = connection.execute("SELECT * FROM samples WHERE trial_id = ? ORDER BY seq", (first,)).fetchall()
        server.send_signal(signal.SIGKILL)
        server.wait(10)
    finally:
        kill_process_group(server)

    database = tmp_path / "burrowlab.db"
    with sqlite3.connect(database) as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        status, n_samples = connection.execute("SELECT status, n_samples FROM trials WHERE id = ?", (first,)).fetchone()
        seqs = [
            row[0] for row in connection.execute("SELECT seq FROM samples WHERE trial_id = ? ORDER BY seq", (first,))
        ]
        after = connection.execute("SELECT * FROM samples WHERE trial_id = ? ORDER BY seq", (first,)).fetchall()
        n_trials = connection.execute("SELECT count(*) FROM trials").fetchone()[0]
    assert status == "running"  # nobody was left to say otherwise
    assert seqs == list(range(len(seqs))) and len(seqs) == n_samples >= 20  # summaries commit with their samples
    assert after[: len(committed)] == committed  # every row committed before the kill is there, value for value

    restarted = start_server(tmp_path, port, BURROWLAB_SIM_SPEED="0")
    try:
        crashed = httpx.get(f"{base}/api/trials/{first}").json()
        assert crashed["status"] == "failed" and "interrupted" in crashed["exit_reason"]
        assert crashed["n_samples"] == len(seqs)
        samples = httpx.get(f"{base}/api/trials/{first}/samples").json()["samples"]
        assert [s["seq"] for s in samples] == seqs
        wait_for(lambda: httpx.get(f"{base}/api/trials/{second}").json()["status"] == "succeeded", timeout_s=30)
        assert httpx.get(f"{base}/api/trials/{second}").json()["n_samples"] == 600
        # Never run twice: the interrupted trial kept its samples and no new trial took its place.
        assert httpx.get(f"{base}/api/trials/{first}/samples").json()["samples"] == samples
        assert httpx.get(f"{base}/api/trials").json()["total"] == n_trials == 2
    finally:
        stop_server(restarted)


def test_sigkill_during_training_fails_the_job_and_model_and_the_next_server_trains_again(tmp_path):
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    env = {"BURROWLAB_SIM_SPEED": "0", "BURROWLAB_DASK_WORKERS": "1"}
    server = start_server(tmp_path, port, **env)
    try:
        httpx.post(f"{base}/api/batches", json={"strategy": "random", "count": 4, "duration_s": 8, "rate_hz": 5})
        wait_for(
            lambda: (
                httpx.get(f"{base}/api/queue").json()["state"] == "idle"
                and httpx.get(f"{base}/api/trials", params={"status": "succeeded"}).json()["total"] == 4
            )
        )
        accepted = httpx.post(
            f"{base}/api/models", json={"epochs": 10000, "hyperparameters": {"patience": 10000}}
        ).json()
        job_url = f"{base}/api/jobs/{accepted['job_id']}"
        wait_for(lambda: httpx.get(job_url).json()["progress"] > 0, timeout_s=60)
        server.send_signal(signal.SIGKILL)
        server.wait(10)
    finally:
        kill_process_group(server)  # the killed server's Dask workers

    with sqlite3.connect(tmp_path / "burrowlab.db") as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        job_status = connection.execute("SELECT status FROM jobs WHERE id = ?", (accepted["job_id"],)).fetchone()[0]
        n_samples = connection.execute("SELECT count(*) FROM samples").fetchone()[0]
    assert job_status == "running"

    restarted = start_server(tmp_path, port, **env)
    try:
        job = httpx.get(job_url).json()
        assert job["status"] == "failed" and job["error"] == "interrupted by restart"
        assert httpx.get(f"{base}/api/models/{accepted['model_id']}").json()["status"] == "failed"
        assert sum(t["n_samples"] for t in httpx.get(f"{base}/api/trials").json()["items"]) == n_samples == 4 * 40
        again = httpx.post(f"{base}/api/models", json={"epochs": 2}).json()
        wait_for(lambda: httpx.get(f"{base}/api/jobs/{again['job_id']}").json()["status"] == "succeeded", 120)
    finally:
        stop_server(restarted)
