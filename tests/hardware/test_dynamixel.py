"""The real adapter, through dynamixel-sdk, against the servo-bus and sensor-board emulators."""

from __future__ import annotations

import numpy as np
import pytest
from burrowlab.db import make_engine, make_sessionmaker
from burrowlab.hardware import control_table as reg
from burrowlab.hardware import emulator as emu
from burrowlab.hardware.dynamixel import DynamixelRobot, default_motor_ids, joint_to_ticks, ticks_to_joint
from burrowlab.hardware.protocol import Robot, RobotFault
from burrowlab.trials import service as trials
from burrowlab.trials.models import Sample, Trial, TrialStatus
from burrowlab.trials.runner import TrialRunner
from burrowlab.trials.schemas import SinusoidBatch
from sqlalchemy import select

from tests.conftest import wait_for


@pytest.fixture
def hardware():
    bus = emu.ServoBusEmulator(list(range(1, 11)))
    board = emu.SensorBoardEmulator(lambda: (45.0, 35.0, 25.0))
    robot = DynamixelRobot(port=bus.device, sensor_port=board.device, sensor_stall_s=1.0)
    yield bus, board, robot
    robot.close()
    board.close()
    bus.close()


@pytest.fixture
def sessions(data_dir):
    engine = make_engine(f"sqlite:///{data_dir / 'burrowlab.db'}")
    yield make_sessionmaker(engine)
    engine.dispose()


def test_angles_convert_exactly_and_are_clamped_first():
    np.testing.assert_array_equal(
        joint_to_ticks(np.array([0.0, -120, 120, 90, -200, 500])), [2048, 683, 3413, 3072, 683, 3413]
    )
    np.testing.assert_allclose(ticks_to_joint(joint_to_ticks(np.array([10.0, -33.3]))), [10.0, -33.3], atol=360 / 4096)
    assert (
        default_motor_ids()["pitch_0"] == 1 and default_motor_ids()["yaw_0"] == 2 and default_motor_ids()["yaw_4"] == 10
    )


def test_it_is_a_robot(hardware):
    assert isinstance(hardware[2], Robot)


def test_connect_configures_every_axis(hardware):
    bus, _, robot = hardware
    robot.connect()
    for servo in bus.servos.values():
        assert servo.get(reg.TORQUE_ENABLE, 1) == 1 and servo.get(reg.OPERATING_MODE, 1) == 3
        assert (servo.get(reg.MIN_POSITION_LIMIT, 4), servo.get(reg.MAX_POSITION_LIMIT, 4)) == (683, 3413)
        assert servo.get(reg.RETURN_DELAY, 1) == 0
        assert servo.get(reg.INDIRECT_ADDRESS, 2) == reg.PRESENT_POSITION


def test_a_full_trial_runs_on_the_emulated_robot(hardware, sessions):
    _, _, robot = hardware
    with sessions.begin() as session:
        batch = trials.create_batch(
            session, request=SinusoidBatch(strategy="sinusoid", count=1, duration_s=1.5, rate_hz=10)
        )
        (trial_id,) = trials.trial_ids_of(session, batch_id=batch.id)
    TrialRunner(sessions=sessions, robot=robot).run_pending()
    with sessions() as session:
        trial = session.get(Trial, trial_id)
        samples = session.scalars(select(Sample).where(Sample.trial_id == trial_id).order_by(Sample.seq)).all()
    assert trial.status == TrialStatus.succeeded and trial.robot == "dynamixel" and len(samples) == 15
    assert samples[-1].height_mid_cm == pytest.approx(35.0, rel=1e-3)
    assert samples[-1].pos_yaw_0 == pytest.approx(samples[-1].cmd_yaw_0, abs=1.0)  # the servos followed


def test_a_missing_motor_at_connect_is_named(hardware):
    bus, _, robot = hardware
    del bus.servos[7]  # pitch_3
    with pytest.raises(RobotFault, match="pitch_3"):
        robot.connect()


def test_a_servo_that_stops_answering_fails_the_trial_naming_it(hardware):
    bus, _, robot = hardware
    robot.start_trial(seed=0, rate_hz=10)
    robot.move(np.zeros(10))
    robot.read()
    bus.inject(4, "timeout")  # yaw_1
    with pytest.raises(RobotFault, match="yaw_1"):
        robot.read()


def test_a_corrupt_reply_is_retried(hardware):
    bus, _, robot = hardware
    robot.start_trial(seed=0, rate_hz=10)
    bus.inject(2, "corrupt", count=1)
    assert robot.read().positions_deg.shape == (10,)


def test_an_overload_alert_stops_everything_and_latches_until_reboot(hardware):
    bus, _, robot = hardware
    robot.start_trial(seed=0, rate_hz=10)
    bus.inject(9, "overload")  # pitch_4
    with pytest.raises(RobotFault, match=r"pitch_4.*overload"):
        robot.read()
    wait_for(lambda: all(s.get(reg.TORQUE_ENABLE, 1) == 0 for s in bus.servos.values()), timeout_s=2)
    with pytest.raises(RobotFault, match="reboot"):
        robot.start_trial(seed=1, rate_hz=10)
    robot.reboot()
    robot.start_trial(seed=1, rate_hz=10)
    assert all(s.get(reg.TORQUE_ENABLE, 1) == 1 for s in bus.servos.values())
    assert robot.read().extras["max_temperature_c"] == 31.0


def test_each_trial_sets_the_motion_profile_and_watchdog_from_its_rate(hardware):
    from burrowlab.hardware.dynamixel import motion_profile

    bus, _, robot = hardware
    robot.start_trial(seed=0, rate_hz=2.53)
    velocity, acceleration, watchdog = motion_profile(2.53)
    assert (velocity, watchdog) == (266, 60)
    for servo in bus.servos.values():
        assert servo.get(reg.PROFILE_VELOCITY, 4) == velocity and servo.get(reg.PROFILE_ACCELERATION, 4) == acceleration
        assert servo.get(reg.BUS_WATCHDOG, 1) == watchdog
    assert motion_profile(50)[2] == 3 and motion_profile(0.01)[2] == 127
