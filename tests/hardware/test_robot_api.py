"""The robot over REST: status, the latched emergency stop, reboot; and BurrowLab on the emulated hardware."""

from __future__ import annotations

import pytest
from burrowlab.hardware import control_table as reg
from burrowlab.hardware import emulator as emu

from tests.conftest import wait_for, wait_until_finished


def test_the_estop_stops_the_trial_at_once_and_latches_until_cleared(make_client):
    client = make_client(sim_speed=5.0)
    batch = client.post("/api/batches", json={"strategy": "random", "count": 2, "duration_s": 60}).json()
    first, second = batch["trial_ids"]
    wait_for(lambda: client.get(f"/api/trials/{first}").json()["status"] == "running")
    stopped = client.post("/api/robot/estop").json()
    assert stopped["estop"] is True and stopped["aborted_trial_id"] == first
    (trial,) = wait_until_finished(client, [first], timeout_s=5)
    assert trial["status"] == "aborted" and trial["exit_reason"] == "aborted: emergency stop"
    queue = client.get("/api/queue").json()
    assert queue["estop"] is True and queue["state"] == "paused"
    assert client.post("/api/queue/resume").status_code == 409
    wait_for(lambda: client.get("/api/queue").json()["current_trial_id"] is None)
    assert client.get(f"/api/trials/{second}").json()["status"] == "queued"  # nothing moves while latched
    assert client.post("/api/robot/estop/clear").json()["estop"] is False
    wait_for(lambda: client.get(f"/api/trials/{second}").json()["status"] == "running")
    client.post("/api/robot/estop")


def test_robot_status_and_reboot_on_the_simulator(client):
    body = client.get("/api/robot").json()
    assert body["kind"] == "sim" and body["estop"] is False and body["alert"] is None
    response = client.post("/api/robot/reboot")
    assert response.status_code == 409 and "nothing to reboot" in response.json()["detail"]


@pytest.fixture
def emulated(make_client):
    bus = emu.ServoBusEmulator(list(range(1, 11)))
    board = emu.SensorBoardEmulator(lambda: (44.0, 33.0, 22.0))
    client = make_client(robot="dynamixel", dxl_port=bus.device, sensor_port=board.device)
    yield client, bus
    bus.close()
    board.close()


def test_burrowlab_runs_trials_on_the_emulated_hardware(emulated):
    client, _ = emulated
    assert client.get("/api/health").json()["robot"] == "dynamixel"
    batch = client.post(
        "/api/batches", json={"strategy": "sinusoid", "count": 1, "duration_s": 1, "rate_hz": 10}
    ).json()
    (trial,) = wait_until_finished(client, batch["trial_ids"], timeout_s=20)
    assert trial["status"] == "succeeded" and trial["n_samples"] == 10 and trial["robot"] == "dynamixel"
    assert trial["final_height_cm"] == pytest.approx(33.0, rel=1e-3)
    status = client.get("/api/robot").json()
    assert status["sensor_link"]["samples"] > 0 and status["sensor_link"]["bad_checksums"] == 0


def test_an_overload_fails_the_trial_and_blocks_the_next_until_reboot(emulated):
    client, bus = emulated
    bus.inject(3, "overload")  # pitch_1
    batch = client.post(
        "/api/batches", json={"strategy": "sinusoid", "count": 2, "duration_s": 1, "rate_hz": 10}
    ).json()
    first, second = wait_until_finished(client, batch["trial_ids"], timeout_s=20)
    assert first["status"] == "failed" and "pitch_1" in first["exit_reason"] and "overload" in first["exit_reason"]
    assert second["status"] == "failed" and "reboot" in second["exit_reason"]
    alert = client.get("/api/robot").json()["alert"]
    assert alert == {"motor": "pitch_1", "id": 3, "bits": reg.OVERLOAD_BIT, "description": "overload"}
    assert client.post("/api/robot/reboot").json()["alert"] is None
    again = client.post(
        "/api/batches", json={"strategy": "sinusoid", "count": 1, "duration_s": 1, "rate_hz": 10}
    ).json()
    assert wait_until_finished(client, again["trial_ids"], timeout_s=20)[0]["status"] == "succeeded"


def test_servo_health_is_stored_and_a_hot_servo_pauses_the_queue(emulated):
    client, bus = emulated
    bus.servos[5].put(reg.PRESENT_TEMPERATURE, 1, 80)  # pitch_2, over the 70 °C default limit
    batch = client.post(
        "/api/batches", json={"strategy": "sinusoid", "count": 2, "duration_s": 1, "rate_hz": 10}
    ).json()
    first, second = batch["trial_ids"]
    (trial,) = wait_until_finished(client, [first], timeout_s=20)
    assert trial["status"] == "succeeded"  # the trial in progress finishes; the queue stops after it
    queue = wait_for(lambda: (q := client.get("/api/queue").json())["current_trial_id"] is None and q)
    assert queue["state"] == "paused" and "80" in queue["pause_reason"]
    assert client.get(f"/api/trials/{second}").json()["status"] == "queued"
    samples = client.get(f"/api/trials/{first}/samples").json()["samples"]
    assert samples[-1]["max_temperature_c"] == 80 and samples[-1]["min_voltage_v"] == 12.0
    csv_text = client.get(f"/api/trials/{first}/samples.csv").text
    assert csv_text.splitlines()[0].endswith("max_load_pct,min_voltage_v,max_temperature_c")
    client.post("/api/queue/pause")


def test_a_stalled_sensor_stream_fails_the_trial_with_a_clear_reason(make_client):
    bus = emu.ServoBusEmulator(list(range(1, 11)))
    board = emu.SensorBoardEmulator(lambda: (44.0, 33.0, 22.0))
    try:
        client = make_client(robot="dynamixel", dxl_port=bus.device, sensor_port=board.device)
        board.paused = True  # the board is on but sends nothing
        batch = client.post(
            "/api/batches", json={"strategy": "random", "count": 1, "duration_s": 1, "rate_hz": 10}
        ).json()
        (trial,) = wait_until_finished(client, batch["trial_ids"], timeout_s=20)
        assert trial["status"] == "failed" and "sensor stream stalled" in trial["exit_reason"]
    finally:
        bus.close()
        board.close()
