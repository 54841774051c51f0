import csv
import os
import subprocess
import sys

from burrowlab.cli import app
from typer.testing import CliRunner

runner = CliRunner()


def test_campaign_writes_the_dataset_and_the_figure(tmp_path):
    out = tmp_path / "campaign"
    result = runner.invoke(app, ["campaign", "--preset", "paper", "--out", str(out), "--duration-s", "2"])
    assert result.exit_code == 0, result.output
    with (out / "samples.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 270 * 5
    assert {r["strategy"] for r in rows} == {"random", "sinusoid", "epsilon_greedy"}
    assert len({r["trial_id"] for r in rows}) == 270
    png = (out / "results.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    for strategy in ("random", "sinusoid", "epsilon_greedy"):
        assert strategy in result.output


def test_campaign_refuses_an_unknown_preset_naming_the_flag(tmp_path):
    result = runner.invoke(app, ["campaign", "--preset", "mine", "--out", str(tmp_path)])
    assert result.exit_code != 0 and "--preset" in result.output


def test_campaign_refuses_a_bad_duration_naming_the_flag(tmp_path):
    result = runner.invoke(app, ["campaign", "--out", str(tmp_path), "--duration-s", "-1"])
    assert result.exit_code != 0 and "--duration-s" in result.output


def test_campaign_will_not_overwrite_an_earlier_campaign(tmp_path):
    (tmp_path / "campaign.db").write_bytes(b"")
    result = runner.invoke(app, ["campaign", "--out", str(tmp_path), "--duration-s", "1"])
    assert result.exit_code != 0 and "--out" in result.output


def test_serve_names_a_bad_setting(tmp_path):
    env = {**os.environ, "BURROWLAB_SIM_SPEED": "-2", "BURROWLAB_DATA_DIR": str(tmp_path)}
    result = subprocess.run(
        [sys.executable, "-m", "burrowlab", "serve", "--port", "8799"], env=env, capture_output=True, text=True
    )
    assert result.returncode != 0
    assert "BURROWLAB_SIM_SPEED" in result.stderr


def test_serve_refuses_a_bad_port_naming_the_flag():
    result = runner.invoke(app, ["serve", "--port", "0"])
    assert result.exit_code != 0 and "--port" in result.output


def test_serve_refuses_more_than_one_worker_or_a_reloader():
    result = runner.invoke(app, ["serve", "--workers", "2"])
    assert result.exit_code != 0 and "--workers" in result.output
    result = runner.invoke(app, ["serve", "--reload"])
    assert result.exit_code != 0 and "--reload" in result.output


def test_hardware_emulate_prints_its_devices_and_check_reads_them():
    import signal

    emulate = subprocess.Popen(
        [sys.executable, "-m", "burrowlab", "hardware", "emulate"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        bus, board = emulate.stdout.readline().strip(), emulate.stdout.readline().strip()
        assert bus.startswith("/dev/") and board.startswith("/dev/") and bus != board
        result = runner.invoke(app, ["hardware", "check", "--port", bus, "--sensor-port", board])
        assert result.exit_code == 0, result.output
        assert result.output.count("2XL430") == 10
        for name in ("yaw_0", "pitch_4"):
            assert name in result.output
        assert "sensors: head" in result.output and "'bad_checksums': 0" in result.output
    finally:
        emulate.send_signal(signal.SIGINT)
        emulate.wait(10)


def test_hardware_check_without_a_port_names_the_flag():
    result = runner.invoke(app, ["hardware", "check"])
    assert result.exit_code != 0 and "--port" in result.output


def test_hardware_check_reports_a_bus_where_nobody_answers(tmp_path):
    from burrowlab.hardware.emulator import ServoBusEmulator

    empty = ServoBusEmulator([])
    try:
        result = runner.invoke(app, ["hardware", "check", "--port", empty.device])
        assert result.exit_code == 1 and "FAILED" in result.output and "yaw_0" in result.output
    finally:
        empty.close()
