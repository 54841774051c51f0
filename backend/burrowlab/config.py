"""Settings: every field is also an environment variable ``BURROWLAB_<NAME>`` (e.g. BURROWLAB_DATA_DIR)."""

from __future__ import annotations

import os
import subprocess
from functools import cached_property
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from burrowlab import __version__
from burrowlab.auth.policy import AuthMode
from burrowlab.robot.body import AxisOrder, BodyGeometry

REPO_ROOT = Path(__file__).resolve().parents[2]


def code_version() -> str:
    """The package version and, in a git checkout, the commit (with +dirty for uncommitted changes)."""
    try:
        commit = subprocess.run(
            ["git", "describe", "--always", "--dirty=+dirty", "--abbrev=12"],
            cwd=REPO_ROOT,
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return f"{__version__}+{commit}" if commit else __version__


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="BURROWLAB_", extra="ignore")

    data_dir: Path = Field(Path("data"), description="where the SQLite database lives")
    database_url: str | None = Field(None, description="SQLAlchemy URL; default: sqlite under data_dir")
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    robot: Literal["sim", "dynamixel"] = Field("sim", description="which robot the runner drives")
    dxl_port: str | None = Field(None, description="the servo bus (e.g. /dev/ttyACM0), for robot=dynamixel")
    dxl_baud: int = Field(1_000_000, gt=0)
    sensor_port: str | None = Field(None, description="the sensor board's serial port, for robot=dynamixel")
    motor_ids: dict[str, int] | None = Field(None, description='JSON {"yaw_0": 2, ...}; default pitch 2s+1, yaw 2s+2')
    sim_speed: float = Field(1.0, ge=0.0, description="1 = real time, 0 = as fast as possible")
    segment_lengths_m: tuple[float, float, float, float, float] = (0.065, 0.065, 0.065, 0.065, 0.065)
    joint_axis_order: AxisOrder = "pitch_yaw"
    max_temperature_c: float = Field(70.0, gt=0, description="a servo this hot pauses the queue")
    max_load_pct: float = Field(90.0, gt=0, description="a servo this loaded pauses the queue")
    flush_interval_s: float = Field(1.0, gt=0.0, description="longest wall time between sample commits")
    queue_poll_s: float = Field(0.1, gt=0.0, description="how often an idle runner looks for queued trials")
    sqlite_busy_timeout_ms: int = Field(5000, ge=0)
    dask_scheduler: str | None = Field(None, description="tcp://host:8786 of an existing cluster; unset: embedded")
    dask_connect_timeout_s: float = Field(20.0, gt=0.0, description="how long to try reaching the scheduler")
    dask_workers: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1, le=256)
    torch_threads: int = Field(1, ge=1, le=256, description="torch threads in each worker")
    viser: bool = Field(True, description="serve the 3D pose view (viser)")
    viser_port: int = Field(
        8081, ge=0, le=65535, description="viser's port (it moves up if taken; see /api/live/scene)"
    )
    frontend_dir: Path = Field(REPO_ROOT / "frontend" / "dist", description="the built dashboard")
    job_cancel_grace_s: float = Field(5.0, gt=0.0, description="how long a cancelled task may take to stop")
    max_concurrent_writes: int = Field(8, ge=1, le=1000, description="changes handled at once; more wait in line")
    csv_cache_mb: int = Field(256, ge=0, le=65536, description="memory for finished trials' CSV rows")
    worker_nice: int = Field(10, ge=0, le=19, description="embedded Dask workers run this much nicer than the API")
    auth: AuthMode = Field("auto", description="tokens needed? auto: off on a loopback host, on for any other")
    cors_origins: list[str] = Field(
        default_factory=list, description="JSON list of origins whose pages may call the API; default: none"
    )

    @field_validator("segment_lengths_m")
    @classmethod
    def _positive_lengths(cls, lengths: tuple[float, ...]) -> tuple[float, ...]:
        if any(not (length > 0) for length in lengths):
            raise ValueError("every segment length must be positive")
        return lengths

    @property
    def sqlalchemy_url(self) -> str:
        return self.database_url or f"sqlite:///{self.data_dir / 'burrowlab.db'}"

    @property
    def models_dir(self) -> Path:
        return self.data_dir / "models"

    @cached_property
    def code_version(self) -> str:
        return code_version()

    @cached_property
    def geometry(self) -> BodyGeometry:
        return BodyGeometry(segment_lengths_m=self.segment_lengths_m, axis_order=self.joint_axis_order)
