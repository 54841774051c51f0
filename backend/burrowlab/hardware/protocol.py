"""The robot as the runner sees it: a small capability protocol that the simulator and the real servos share.

The runner owns exactly one ``Robot``. Per trial it calls ``start_trial``, then for every sample ``move`` (goal
positions) and, once the sample's period has passed on the runner's clock, ``advance_to`` and ``read``; finally
``end_trial``. The runner keeps the wall clock, so that an abort can interrupt the wait; ``time_scale`` tells it
how many wall seconds one trial second takes (1 for real hardware; 0 lets a simulator run as fast as it can).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Reading:
    """One sample of every sensor, taken at trial time ``t_s``."""

    t_s: float
    positions_deg: np.ndarray  # (10,) measured joint angles, MOTOR_NAMES order, 0 = straight
    fields_ut: np.ndarray  # (3, 3) magnetometers: head (IMU), middle, tail; x, y, z in each sensor's frame
    quaternion_wxyz: np.ndarray  # (4,) head orientation from the IMU
    accel_m_s2: np.ndarray  # (3,)
    gyro_rad_s: np.ndarray  # (3,)
    extras: dict[str, float] = field(default_factory=dict)  # device health where a device reports it


class RobotFault(RuntimeError):
    """The robot cannot go on with this trial (a servo stopped answering, a sensor stream stalled...)."""


@runtime_checkable
class Robot(Protocol):
    kind: str
    time_scale: float

    def start_trial(self, *, seed: int, rate_hz: float) -> None:
        """Prepare for a trial: straighten the body, reset timing; a simulator lays a fresh bed from ``seed``."""

    def move(self, goal_deg: np.ndarray) -> None:
        """Command goal joint angles (degrees, 0 = straight); values beyond ±120° are clipped."""

    def advance_to(self, t_s: float) -> None:
        """Trial time ``t_s`` has been reached on the runner's clock; a simulator integrates up to it."""

    def read(self) -> Reading:
        """Sample servos, IMU and magnetometers now."""

    def end_trial(self) -> None:
        """Stop moving and hold a safe pose."""

    def emergency_stop(self) -> None:
        """Stop all motion now: torque off on every motor (a simulator freezes). The next trial re-enables it."""

    def close(self) -> None:
        """Release the device."""
