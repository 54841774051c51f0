"""docker-compose.yml cannot be run here (no Docker engine): check that it describes the topology that
tests/jobs/test_topology.py runs without Docker, with settings the app really reads."""

from pathlib import Path

import yaml
from burrowlab.config import Settings

ROOT = Path(__file__).resolve().parents[1]


def test_compose_describes_api_scheduler_workers_and_postgres():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = compose["services"]
    assert set(services) == {"db", "scheduler", "worker", "api"}
    assert services["scheduler"]["command"][:2] == ["dask", "scheduler"]
    worker = services["worker"]
    assert worker["command"][:3] == ["dask", "worker", "tcp://scheduler:8786"]
    assert worker["image"] == services["api"]["image"] == services["scheduler"]["image"]  # one image
    api = services["api"]
    env = api["environment"]
    assert env["BURROWLAB_DASK_SCHEDULER"] == "tcp://scheduler:8786"
    assert env["BURROWLAB_DATABASE_URL"].startswith("postgresql+psycopg://")
    assert api["environment"]["BURROWLAB_AUTH"] == "on"  # published beyond loopback, so tokens are required
    assert services["scheduler"]["environment"]["DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"] == "0"
    for name in env:
        assert name.removeprefix("BURROWLAB_").lower() in Settings.model_fields, name


def test_the_image_installs_the_postgres_driver_the_compose_file_uses():
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert "[postgres]" in dockerfile
    assert "psycopg" in (ROOT / "pyproject.toml").read_text()
