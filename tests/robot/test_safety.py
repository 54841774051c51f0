import numpy as np
import pytest
from burrowlab.robot.safety import SERVO_SPEED_DEG_S, UnsafeSequence, check_sequence


def test_a_sequence_within_limits_and_speed_passes():
    steps = np.linspace(0, 100, 20)[:, None] * np.ones((1, 10))
    check_sequence(steps, rate_hz=2.53)


def test_an_angle_beyond_the_limit_is_named():
    commands = np.zeros((5, 10))
    commands[3, 7] = 121.0
    with pytest.raises(UnsafeSequence, match="step 3, motor pitch_2") as caught:
        check_sequence(commands, rate_hz=1.0)
    assert (caught.value.step, caught.value.motor) == (3, "pitch_2")


def test_a_step_faster_than_the_servo_is_named_and_the_first_step_starts_straight():
    reach = SERVO_SPEED_DEG_S / 10
    commands = np.zeros((4, 10))
    commands[:, 1] = [reach * 0.9, reach * 1.8, reach * 3.0, 0.0]  # the third step jumps too far
    with pytest.raises(UnsafeSequence, match="step 2, motor yaw_1"):
        check_sequence(commands, rate_hz=10)
    first = np.zeros((1, 10))
    first[0, 4] = reach * 1.5
    with pytest.raises(UnsafeSequence, match="step 0, motor yaw_4"):
        check_sequence(first, rate_hz=10)


def test_nan_is_unsafe():
    commands = np.zeros((2, 10))
    commands[1, 0] = np.nan
    with pytest.raises(UnsafeSequence, match="step 1, motor yaw_0"):
        check_sequence(commands, rate_hz=1)
