import numpy as np
import pytest
from burrowlab.hardware.protocol import Robot
from burrowlab.hardware.simulated import SimulatedRobot


def test_the_simulator_implements_the_robot_protocol():
    assert isinstance(SimulatedRobot(speed=0), Robot)


@pytest.mark.parametrize(("speed", "scale"), [(0, 0.0), (1, 1.0), (4, 0.25)])
def test_speed_sets_the_time_scale(speed, scale):
    assert SimulatedRobot(speed=speed).time_scale == scale


def test_negative_speed_is_refused():
    with pytest.raises(ValueError):
        SimulatedRobot(speed=-1)


def test_commands_in_readings_out():
    robot = SimulatedRobot(speed=0)
    robot.start_trial(seed=1, rate_hz=2.53)
    robot.move(np.full(10, 10.0))
    robot.advance_to(2.0)
    reading = robot.read()
    assert reading.t_s == pytest.approx(2.0)
    np.testing.assert_allclose(reading.positions_deg, 10.0)
    assert reading.fields_ut.shape == (3, 3)
    assert reading.quaternion_wxyz.shape == (4,) and reading.gyro_rad_s.shape == (3,)
    robot.end_trial()


def test_wrong_command_shape_is_refused():
    robot = SimulatedRobot(speed=0)
    robot.start_trial(seed=1, rate_hz=2.53)
    with pytest.raises(ValueError):
        robot.move(np.zeros(9))


def test_each_trial_starts_straight_in_a_fresh_bed():
    robot = SimulatedRobot(speed=0)
    robot.start_trial(seed=1, rate_hz=2.53)
    robot.move(np.full(10, 60.0))
    robot.advance_to(5.0)
    robot.end_trial()
    robot.start_trial(seed=2, rate_hz=2.53)
    np.testing.assert_allclose(robot.read().positions_deg, 0.0)
