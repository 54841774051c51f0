"""The live bus and ``WS /api/live``: schema first, batched sequenced messages, resume, gaps."""

from __future__ import annotations

import pytest
from burrowlab.live.bus import LiveBus

from tests.conftest import free_port, wait_until_finished


def test_the_bus_numbers_messages_and_replays_after_a_sequence_number():
    bus = LiveBus(capacity=10)
    for i in range(5):
        bus.publish("sample", value=i)
    backlog = bus.since(2)
    assert [m["seq"] for m in backlog.messages] == [3, 4, 5] and backlog.gap_from is None
    assert bus.since(5).messages == []


def test_a_reader_left_behind_by_the_ring_is_told_of_the_gap():
    bus = LiveBus(capacity=10)
    for i in range(25):
        bus.publish("sample", value=i)
    backlog = bus.since(3)
    assert (backlog.gap_from, backlog.gap_to) == (4, 15)
    assert [m["seq"] for m in backlog.messages] == list(range(16, 26))


def test_bus_fields_cannot_be_overwritten():
    with pytest.raises(ValueError):
        LiveBus().publish("sample", seq=3)


def test_a_very_slow_reader_drops_to_the_newest():
    bus = LiveBus(capacity=100)
    for i in range(100):
        bus.publish("sample", value=i)
    backlog = bus.since(0, limit=10)
    assert [m["seq"] for m in backlog.messages] == list(range(91, 101)) and backlog.gap_to == 90


def collect(websocket, predicate, limit: int = 500) -> list[dict]:
    seen = []
    for _ in range(limit):
        message = websocket.receive_json()
        seen.append(message)
        if predicate(message):
            return seen
    raise AssertionError("message not seen")


def test_the_live_socket_streams_a_running_trial(make_client):
    client = make_client(sim_speed=20.0)
    with client.websocket_connect("/api/live") as websocket:
        schema = websocket.receive_json()
        assert schema["type"] == "schema" and "sample" in schema["messages"] and schema["session_id"]
        batch = client.post("/api/batches", json={"strategy": "sinusoid", "count": 1, "duration_s": 10}).json()
        trial_id = batch["trial_ids"][0]
        seen = collect(
            websocket,
            lambda m: (
                m["type"] == "batch" and any(i["type"] == "trial" and i["status"] == "succeeded" for i in m["items"])
            ),
        )
    items = [i for m in seen if m["type"] == "batch" for i in m["items"]]
    samples = [i for i in items if i["type"] == "sample"]
    assert [s["sample"] for s in samples] == list(range(25)) and all(s["trial_id"] == trial_id for s in samples)
    assert len(samples[0]["cmd_deg"]) == 10 and len(samples[0]["heights_cm"]) == 3
    assert [i["seq"] for i in items] == sorted(i["seq"] for i in items)
    assert any(i["type"] == "queue" and i["state"] == "running" for i in items)
    batches = [m for m in seen if m["type"] == "batch"]
    assert len(batches) < len(samples)  # batched, not one message per sample
    stored = wait_until_finished(client, [trial_id])[0]
    assert stored["n_samples"] == 25


def test_reconnecting_resumes_or_reports_a_restart(client):
    bus = client.app.state.bus
    for i in range(5):
        bus.publish("sample", value=i)
    with client.websocket_connect(f"/api/live?session_id={bus.session_id}&since=2") as websocket:
        assert websocket.receive_json()["type"] == "schema"
        batch = websocket.receive_json()
        assert batch["type"] == "batch" and [i["seq"] for i in batch["items"]] == [3, 4, 5]
    with client.websocket_connect("/api/live?session_id=old-server&since=2") as websocket:
        assert websocket.receive_json()["type"] == "schema"
        assert websocket.receive_json() == {"type": "gap", "reason": "restart", "session_id": bus.session_id}


@pytest.mark.parametrize("query", ["since=-1", "since=abc"])
def test_bad_resume_parameters_are_refused(client, query):
    from starlette.websockets import WebSocketDisconnect

    with pytest.raises(WebSocketDisconnect), client.websocket_connect(f"/api/live?{query}") as websocket:
        websocket.receive_json()


def test_the_3d_view_follows_the_live_samples(make_client, tmp_path):

    client = make_client(sim_speed=20.0, viser=True, viser_port=free_port())
    scene = client.get("/api/live/scene").json()
    assert scene["port"] > 0 and scene["url"].endswith(f":{scene['port']}/")
    import httpx

    page = httpx.get(f"http://127.0.0.1:{scene['port']}/", timeout=10)
    assert page.status_code == 200 and "<html" in page.text.lower()
    before = scene["frames"]
    batch = client.post("/api/batches", json={"strategy": "sinusoid", "count": 1, "duration_s": 10}).json()
    wait_until_finished(client, batch["trial_ids"])
    assert client.get("/api/live/scene").json()["frames"] > before


def test_the_3d_view_can_be_off(client):
    assert client.get("/api/live/scene").status_code == 503


def test_a_finished_trial_replays_in_vizers_player(client):
    batch = client.post("/api/batches", json={"strategy": "sinusoid", "count": 1, "duration_s": 10}).json()
    (trial,) = wait_until_finished(client, batch["trial_ids"])
    recording = client.get(f"/api/trials/{trial['id']}/replay.viser")
    assert recording.status_code == 200 and len(recording.content) > 2000
    page = client.get(f"/api/trials/{trial['id']}/replay.html", follow_redirects=False)
    assert (
        page.status_code == 307 and f"playbackPath=/api/trials/{trial['id']}/replay.viser" in page.headers["location"]
    )
    player = client.get(page.headers["location"])
    assert player.status_code == 200 and "<html" in player.text[:500].lower()
    assert client.get("/api/trials/999/replay.html").status_code == 404
