"""Protocol 2.0 framing against the ROBOTIS e-manual's golden vectors and dynamixel-sdk's own CRC."""

import numpy as np
import pytest
from burrowlab.hardware import protocol2 as p2
from dynamixel_sdk import Protocol2PacketHandler


@pytest.mark.parametrize(
    ("servo_id", "instruction", "params", "expected"),
    [
        (1, p2.PING, b"", "FF FF FD 00 01 03 00 01 19 4E"),  # e-manual: Ping, ID 1
        (1, p2.READ, bytes([0x84, 0, 4, 0]), "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),  # read Present Position
        (1, p2.WRITE, bytes([0x74, 0, 0, 2, 0, 0]), "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),  # Goal = 512
    ],
)
def test_golden_vectors_match_byte_for_byte(servo_id, instruction, params, expected):
    assert p2.build(servo_id, instruction, params) == bytes.fromhex(expected)


def test_crc_matches_dynamixel_sdk():
    rng = np.random.default_rng(0)
    reference = Protocol2PacketHandler()
    for size in (1, 7, 64, 300):
        data = bytes(rng.integers(0, 256, size, dtype=np.uint8))
        assert p2.crc16(data) == reference.updateCRC(0, list(data), len(data))


def test_stuffing_round_trips_and_is_what_the_sdk_sends():
    body = bytes([p2.WRITE, 0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x01, 0xFF, 0xFF, 0xFD])
    stuffed = p2.stuff(body)
    assert stuffed == body[:6] + b"\xfd" + body[6:] + b"\xfd"
    assert p2.unstuff(stuffed) == body
    packet = p2.build(3, p2.WRITE, body[1:])
    (parsed,) = p2.PacketReader().feed(packet)
    assert (parsed.servo_id, parsed.instruction, parsed.params) == (3, p2.WRITE, body[1:])


def test_the_reader_finds_packets_in_a_noisy_stream_and_counts_bad_crcs():
    good = p2.build(2, p2.PING)
    bad = bytearray(p2.build(4, p2.PING))
    bad[-1] ^= 0xFF
    reader = p2.PacketReader()
    packets = reader.feed(b"\x00\x17" + bytes(bad) + good[:5])
    packets += reader.feed(good[5:] + p2.build_status(2, p2.ALERT | p2.DATA_LIMIT_ERROR, b"\x01"))
    assert [(p.servo_id, p.instruction) for p in packets] == [(2, p2.PING), (2, p2.STATUS)]
    assert packets[1].error == p2.ALERT | p2.DATA_LIMIT_ERROR and reader.crc_errors == 1
