"""The CSV cache of finished trials: the same bytes as the uncached export, a running trial never cached, the
memory bound kept, and concurrent downloads rendering each trial once."""

from __future__ import annotations

import threading

from burrowlab.trials import export
from burrowlab.trials.models import Trial, TrialStatus

from tests.conftest import wait_until_finished


def test_cached_export_equals_the_uncached_one_and_skips_running_trials(client):
    batch = client.post("/api/batches", json={"strategy": "random", "count": 3, "duration_s": 4, "rate_hz": 5}).json()
    wait_until_finished(client, batch["trial_ids"])
    sessions = client.app.state.sessions
    first, second, third = batch["trial_ids"]
    with sessions.begin() as session:  # as if the third were still running
        session.get(Trial, third).status = TrialStatus.running
    cache = export.TrialCsvCache(max_bytes=10**8)
    plain = "".join(export.iter_csv(sessions, export.samples_query()))
    cached = "".join(export.iter_trials_csv(sessions, export.matching_trials(), cache))
    assert cached == plain
    assert cache.get(first) and cache.get(second) and cache.get(third) is None
    assert "".join(export.iter_trials_csv(sessions, export.matching_trials(), cache)) == plain  # from the cache
    over_http = client.get("/api/datasets/samples.csv").text
    assert over_http == plain


def test_the_cache_keeps_to_its_bound_dropping_the_least_recently_used():
    cache = export.TrialCsvCache(max_bytes=25)
    cache.put(1, "a" * 10)
    cache.put(2, "b" * 10)
    assert cache.get(1)  # 1 is now the most recently used
    cache.put(3, "c" * 10)
    assert cache.size <= 25 and cache.get(2) is None and cache.get(1) and cache.get(3)
    cache.put(4, "d" * 30)  # bigger than the whole cache: not kept
    assert cache.get(4) is None


def test_concurrent_downloads_render_each_trial_once(client, monkeypatch):
    batch = client.post("/api/batches", json={"strategy": "random", "count": 2, "duration_s": 4, "rate_hz": 5}).json()
    wait_until_finished(client, batch["trial_ids"])
    renders: list[int] = []
    render = export._render_trial

    def counted(sessions, trial_id):
        renders.append(trial_id)
        return render(sessions, trial_id)

    monkeypatch.setattr(export, "_render_trial", counted)
    bodies: list[str] = []
    threads = [
        threading.Thread(target=lambda: bodies.append(client.get("/api/datasets/samples.csv").text)) for _ in range(8)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(set(bodies)) == 1 and len(bodies) == 8
    assert sorted(renders) == sorted(batch["trial_ids"])
