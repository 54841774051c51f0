"""Checks a whole command sequence before it reaches the servos: limits, and steps the servos can make in time."""

from __future__ import annotations

import numpy as np

from burrowlab.robot.body import JOINT_LIMIT_DEG, MOTOR_NAMES

SERVO_SPEED_DEG_S = 61 / 60 * 360  # the 2XL430's no-load speed, 61 rpm


class UnsafeSequence(ValueError):
    def __init__(self, step: int, motor: str, reason: str) -> None:
        super().__init__(f"step {step}, motor {motor}: {reason}")
        self.step, self.motor = step, motor


def check_sequence(commands_deg: np.ndarray, rate_hz: float, *, speed_deg_s: float = SERVO_SPEED_DEG_S) -> None:
    """Raise ``UnsafeSequence`` naming the first step and motor that is beyond ±120° or that moves further in one
    period than the servo can at full speed (from straight, for the first step)."""
    commands = np.asarray(commands_deg, dtype=float)
    beyond = np.argwhere(~np.isfinite(commands) | (np.abs(commands) > JOINT_LIMIT_DEG + 1e-9))
    if len(beyond):
        step, motor = beyond[0]
        raise UnsafeSequence(
            int(step), MOTOR_NAMES[motor], f"{commands[step, motor]:g}° is beyond ±{JOINT_LIMIT_DEG:g}°"
        )
    reach = speed_deg_s / rate_hz
    steps = np.abs(np.diff(np.vstack([np.zeros(commands.shape[1]), commands]), axis=0))
    too_far = np.argwhere(steps > reach + 1e-9)
    if len(too_far):
        step, motor = too_far[0]
        raise UnsafeSequence(
            int(step),
            MOTOR_NAMES[motor],
            f"moves {steps[step, motor]:.1f}° in one period; the servo reaches {reach:.1f}° at {rate_hz:g} Hz",
        )
