"""The sensor line protocol and the host's link, against the board emulator on a pseudo-terminal."""

import time

import numpy as np
import pytest
import serial
from burrowlab.hardware import sensorlink as sl
from burrowlab.hardware.emulator import SensorBoardEmulator
from burrowlab.hardware.protocol import RobotFault

from tests.conftest import wait_for


def test_lines_carry_an_nmea_checksum():
    line = sl.format_line("PING", 7)
    assert line == b"$PING,7*" + sl.checksum("PING,7").encode() + b"\r\n"
    assert sl.parse_line(line) == ("PING", ["7"])
    with pytest.raises(sl.ChecksumError):
        sl.parse_line(b"$PING,8*" + sl.checksum("PING,7").encode())
    with pytest.raises(sl.LineError):
        sl.parse_line(b"garbage")


@pytest.fixture
def board():
    heights = {"value": (40.0, 30.0, 20.0)}
    emulator = SensorBoardEmulator(lambda: heights["value"])
    port = serial.Serial(emulator.device, timeout=0.2)
    link = sl.SensorLink(port, stall_timeout_s=0.5)
    yield emulator, link, heights
    link.close()
    port.close()
    emulator.close()


def test_the_link_streams_samples_whose_fields_give_the_heights(board):
    emulator, link, _ = board
    link.start(rate_hz=20)
    wait_for(lambda: link.samples >= 5, timeout_s=5)
    sample = link.latest()
    np.testing.assert_allclose(8333.0 / np.linalg.norm(sample.fields_ut, axis=1), [40.0, 30.0, 20.0], rtol=1e-3)
    assert emulator.rate_hz == 40 and link.sequence_gaps == 0
    link.stop()


def test_bad_checksums_are_counted_and_a_stalled_stream_fails(board):
    emulator, link, _ = board
    link.start(rate_hz=25)
    wait_for(lambda: link.samples >= 3, timeout_s=5)
    emulator.corrupt_next = 3
    wait_for(lambda: link.bad_checksums >= 3, timeout_s=5)
    wait_for(lambda: link.sequence_gaps >= 1, timeout_s=5)  # the corrupted lines' numbers never arrived
    emulator.paused = True
    time.sleep(0.8)
    with pytest.raises(RobotFault, match="stalled"):
        link.latest()
