"""The Protocol 2.0 emulator, driven through dynamixel-sdk's classic API on its pseudo-terminal."""

import time

import pytest
from burrowlab.hardware import control_table as reg
from burrowlab.hardware import emulator as emu
from burrowlab.hardware import protocol2 as p2
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, PacketHandler, PortHandler

IDS = list(range(1, 11))


@pytest.fixture
def bus():
    emulator = emu.ServoBusEmulator(IDS)
    port = PortHandler(emulator.device)
    assert port.openPort() and port.setBaudRate(1_000_000)
    yield emulator, port, PacketHandler(2.0)
    port.closePort()
    emulator.close()


def test_ping_every_id_reports_a_2xl430(bus):
    _, port, packets = bus
    for servo_id in IDS:
        model, result, error = packets.ping(port, servo_id)
        assert (model, result, error) == (reg.MODEL_2XL430, COMM_SUCCESS, 0)
    _, result, _ = packets.ping(port, 42)
    assert result == COMM_RX_TIMEOUT


def test_the_eeprom_is_locked_while_torque_is_on_and_limits_are_checked(bus):
    _, port, packets = bus
    assert packets.write4ByteTxRx(port, 1, reg.MIN_POSITION_LIMIT, 683)[:2] == (COMM_SUCCESS, 0)
    assert packets.write4ByteTxRx(port, 1, reg.MAX_POSITION_LIMIT, 3413)[:2] == (COMM_SUCCESS, 0)
    assert packets.write1ByteTxRx(port, 1, reg.TORQUE_ENABLE, 1) == (COMM_SUCCESS, 0)
    assert packets.write1ByteTxRx(port, 1, reg.OPERATING_MODE, 3) == (COMM_SUCCESS, p2.ACCESS_ERROR)
    assert packets.write4ByteTxRx(port, 1, reg.GOAL_POSITION, 4000) == (COMM_SUCCESS, p2.DATA_LIMIT_ERROR)
    assert packets.write4ByteTxRx(port, 1, reg.GOAL_POSITION, 3000) == (COMM_SUCCESS, 0)
    assert packets.read4ByteTxRx(port, 1, reg.GOAL_POSITION)[0] == 3000


def test_sync_write_moves_every_servo_toward_its_goal_and_sync_read_sees_it(bus):
    _, port, packets = bus
    for servo_id in IDS:
        packets.write1ByteTxRx(port, servo_id, reg.TORQUE_ENABLE, 1)
    writer = GroupSyncWrite(port, packets, reg.GOAL_POSITION, 4)
    for servo_id in IDS:
        assert writer.addParam(servo_id, list((2048 + 40 * servo_id).to_bytes(4, "little")))
    assert writer.txPacket() == COMM_SUCCESS
    time.sleep(0.3)
    reader = GroupSyncRead(port, packets, reg.PRESENT_POSITION, 4)
    for servo_id in IDS:
        reader.addParam(servo_id)
    assert reader.txRxPacket() == COMM_SUCCESS
    for servo_id in IDS:
        assert reader.isAvailable(servo_id, reg.PRESENT_POSITION, 4)
        assert reader.getData(servo_id, reg.PRESENT_POSITION, 4) == 2048 + 40 * servo_id


def test_motion_takes_time_at_the_servos_speed(bus):
    _, port, packets = bus
    packets.write4ByteTxRx(port, 2, reg.PROFILE_VELOCITY, 10)  # 2.29 rpm: 1000 ticks take about 6 s
    packets.write1ByteTxRx(port, 2, reg.TORQUE_ENABLE, 1)
    packets.write4ByteTxRx(port, 2, reg.GOAL_POSITION, 3048)
    time.sleep(0.2)
    first = packets.read4ByteTxRx(port, 2, reg.PRESENT_POSITION)[0]
    time.sleep(0.2)
    second = packets.read4ByteTxRx(port, 2, reg.PRESENT_POSITION)[0]
    assert 2048 < first < second < 3048  # on its way, not there at once
    assert packets.read1ByteTxRx(port, 2, reg.MOVING)[0] == 1


def test_an_indirect_block_mirrors_the_registers_it_names(bus):
    _, port, packets = bus
    for i, address in enumerate([reg.HARDWARE_ERROR, reg.PRESENT_TEMPERATURE]):
        packets.write2ByteTxRx(port, 3, reg.INDIRECT_ADDRESS + 2 * i, address)
    data, result, _ = packets.readTxRx(port, 3, reg.INDIRECT_DATA, 2)
    assert result == COMM_SUCCESS and data == [0, 31]


def test_faults_timeout_corrupt_overload_and_reboot(bus):
    emulator, port, packets = bus
    emulator.inject(4, "timeout", count=1)
    assert packets.ping(port, 4)[1] == COMM_RX_TIMEOUT
    assert packets.ping(port, 4)[1] == COMM_SUCCESS
    emulator.inject(5, "corrupt", count=1)
    assert packets.ping(port, 5)[1] != COMM_SUCCESS
    assert packets.ping(port, 5)[1] == COMM_SUCCESS
    emulator.inject(6, "overload")
    _, result, error = packets.ping(port, 6)
    assert result == COMM_SUCCESS and error & p2.ALERT
    assert packets.read1ByteTxRx(port, 6, reg.HARDWARE_ERROR)[0] == reg.OVERLOAD_BIT
    assert packets.reboot(port, 6) == (COMM_SUCCESS, 0)
    assert packets.ping(port, 6) == (reg.MODEL_2XL430, COMM_SUCCESS, 0)
    assert packets.read1ByteTxRx(port, 6, reg.HARDWARE_ERROR)[0] == 0
