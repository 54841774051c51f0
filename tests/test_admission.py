"""Writes are admitted a few at a time (the rest wait in the event loop, holding no thread); reads and the
emergency stop are never held back; a burst of 64 plan requests all land."""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor

import httpx
from burrowlab.admission import WriteAdmission

from tests.conftest import wait_for, wait_until_finished


def test_at_most_limit_changes_run_at_once_and_reads_and_estop_pass():
    running = {"now": 0, "most": 0}
    release = asyncio.Event()

    async def app(scope, receive, send):
        running["now"] += 1
        running["most"] = max(running["most"], running["now"])
        if scope["method"] == "POST" and scope["path"] == "/slow":
            await release.wait()
        running["now"] -= 1
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})

    async def scenario():
        transport = httpx.ASGITransport(app=WriteAdmission(app, limit=3))
        async with httpx.AsyncClient(transport=transport, base_url="http://test") as client:
            slow = [asyncio.create_task(client.post("/slow")) for _ in range(10)]
            await asyncio.sleep(0.1)
            assert running["most"] == 3  # three admitted, seven waiting
            assert (await client.get("/slow")).status_code == 200  # a read is not held back
            assert (await client.post("/api/robot/estop")).status_code == 200  # nor is the e-stop
            release.set()
            assert all(r.status_code == 200 for r in await asyncio.gather(*slow))

    asyncio.run(scenario())


def test_a_burst_of_64_plan_requests_all_land(client):
    """Before admission control, 25 of these 64 got 503 "database is busy" after 5 s (bench/load.py)."""
    batch = client.post("/api/batches", json={"strategy": "random", "count": 3, "duration_s": 6, "rate_hz": 5})
    wait_until_finished(client, batch.json()["trial_ids"])
    model = client.post("/api/models", json={"epochs": 1}).json()
    wait_for(lambda: client.get(f"/api/models/{model['model_id']}").json()["status"] == "ready", 120)
    client.post(f"/api/models/{model['model_id']}/alias", json={"alias": "champion"})
    with ThreadPoolExecutor(64) as pool:
        answers = list(pool.map(lambda seed: client.post("/api/plans", json={"seed": seed, "steps": 5}), range(64)))
    assert [a.status_code for a in answers] == [202] * 64, {a.status_code: a.text for a in answers}
    assert len({a.json()["plan_id"] for a in answers}) == 64
