"""DYNAMIXEL Protocol 2.0 framing: CRC-16 (poly 0x8005), byte stuffing, packets and a stream parser.

Pure code (no serial port): the emulator speaks it, and tests hold it against the ROBOTIS e-manual's golden
vectors and dynamixel-sdk's own CRC. Packet: FF FF FD 00 | id | length (2, LE) | instruction | params | CRC (2, LE),
where length counts instruction + params + CRC, after stuffing (FF FF FD in the body becomes FF FF FD FD).
"""

from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE

PING, READ, WRITE, REBOOT, SYNC_READ, SYNC_WRITE, STATUS = 0x01, 0x02, 0x03, 0x08, 0x82, 0x83, 0x55

# The error byte of a status packet: bit 7 is the hardware alert; the low bits say what was wrong with the request.
ALERT = 0x80
RESULT_FAIL, INSTRUCTION_ERROR, CRC_ERROR, DATA_RANGE_ERROR, DATA_LENGTH_ERROR, DATA_LIMIT_ERROR, ACCESS_ERROR = (
    1,
    2,
    3,
    4,
    5,
    6,
    7,
)


def _crc_table() -> list[int]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return table


_TABLE = _crc_table()


def crc16(data: bytes, crc: int = 0) -> int:
    for byte in data:
        crc = ((crc << 8) ^ _TABLE[((crc >> 8) ^ byte) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """Insert 0xFD after every FF FF FD in the instruction-and-parameters part."""
    out = bytearray()
    for byte in body:
        out.append(byte)
        if len(out) >= 3 and out[-3:] == b"\xff\xff\xfd":
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(body):
        out.append(body[i])
        if len(out) >= 3 and out[-3:] == b"\xff\xff\xfd" and i + 1 < len(body) and body[i + 1] == 0xFD:
            i += 1  # drop the stuffed byte
        i += 1
    return bytes(out)


def build(servo_id: int, instruction: int, params: bytes = b"") -> bytes:
    body = stuff(bytes([instruction]) + bytes(params))
    length = len(body) + 2
    frame = HEADER + bytes([servo_id & 0xFF, length & 0xFF, length >> 8]) + body
    return frame + crc16(frame).to_bytes(2, "little")


def build_status(servo_id: int, error: int, params: bytes = b"") -> bytes:
    return build(servo_id, STATUS, bytes([error]) + bytes(params))


@dataclass(frozen=True)
class Packet:
    servo_id: int
    instruction: int
    params: bytes  # unstuffed; for a status packet the error byte comes first

    @property
    def error(self) -> int:
        return self.params[0] if self.instruction == STATUS and self.params else 0


class PacketReader:
    """Feed bytes as they arrive; take whole, CRC-checked packets out. Bad CRCs are counted and skipped."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.crc_errors = 0

    def feed(self, data: bytes) -> list[Packet]:
        self._buffer += data
        packets = []
        while True:
            start = self._buffer.find(HEADER)
            if start < 0:
                del self._buffer[: max(0, len(self._buffer) - 3)]  # keep a possible partial header
                return packets
            del self._buffer[:start]
            if len(self._buffer) < 7:
                return packets
            length = self._buffer[5] | (self._buffer[6] << 8)
            total = 7 + length
            if len(self._buffer) < total:
                return packets
            frame = bytes(self._buffer[:total])
            if crc16(frame[:-2]) != int.from_bytes(frame[-2:], "little"):
                self.crc_errors += 1
                del self._buffer[:4]  # resynchronise on the next header
                continue
            del self._buffer[:total]
            body = unstuff(frame[7:-2])
            packets.append(Packet(servo_id=frame[4], instruction=body[0], params=body[1:]))
