"""The sensor board's line protocol (DESIGN.md section 6), both ends.

Lines are ASCII ``$TYPE,field,...*HH`` with an NMEA-style checksum (XOR of the characters between ``$`` and ``*``).
The board streams ``$S,seq,t_ms,qw,qx,qy,qz,ax,ay,az,gx,gy,gz,hx,hy,hz,cal,m1x,m1y,m1z,m2x,m2y,m2z,status``
(head IMU quaternion, acceleration, gyro and magnetometer; the middle and tail magnetometers, µT) and announces
itself with ``$HELLO``; the host sends ``$RATE,n``, ``$START``, ``$STOP`` and ``$PING,n`` (answered ``$PONG,n``).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from burrowlab.hardware.protocol import RobotFault

SAMPLE_FIELDS = 23


class LineError(ValueError):
    pass


class ChecksumError(LineError):
    pass


def checksum(body: str) -> str:
    value = 0
    for char in body.encode("ascii"):
        value ^= char
    return f"{value:02X}"


def format_line(kind: str, *fields: object) -> bytes:
    body = ",".join([kind, *(f"{f:.4f}" if isinstance(f, float) else str(f) for f in fields)])
    return f"${body}*{checksum(body)}\r\n".encode("ascii")


def parse_line(line: bytes | str) -> tuple[str, list[str]]:
    text = line.decode("ascii", "replace") if isinstance(line, bytes) else line
    text = text.strip()
    if not text.startswith("$") or "*" not in text:
        raise LineError(f"not a sensor line: {text[:40]!r}")
    body, _, given = text[1:].rpartition("*")
    if checksum(body) != given.upper():
        raise ChecksumError("bad checksum")
    kind, *fields = body.split(",")
    return kind, fields


@dataclass(frozen=True)
class SensorSample:
    seq: int
    t_ms: int
    quaternion_wxyz: np.ndarray
    accel_m_s2: np.ndarray
    gyro_rad_s: np.ndarray
    fields_ut: np.ndarray  # (3, 3): head (IMU), middle, tail
    status: int
    received: float  # host monotonic time


def parse_sample(fields: list[str], received: float) -> SensorSample:
    if len(fields) != SAMPLE_FIELDS:
        raise LineError(f"a sample has {SAMPLE_FIELDS} fields, got {len(fields)}")
    v = [float(f) for f in fields]
    return SensorSample(
        seq=int(v[0]),
        t_ms=int(v[1]),
        quaternion_wxyz=np.array(v[2:6]),
        accel_m_s2=np.array(v[6:9]),
        gyro_rad_s=np.array(v[9:12]),
        fields_ut=np.array([v[12:15], v[16:19], v[19:22]]),
        status=int(v[22]),
        received=received,
    )


class SensorLink:
    """Reads the board's stream in a thread; keeps the newest sample and counts what went wrong."""

    def __init__(self, stream, *, stall_timeout_s: float = 1.0) -> None:  # type: ignore[no-untyped-def]
        self._stream = stream  # a pyserial Serial (or anything with readline/write)
        self.stall_timeout_s = stall_timeout_s
        self.bad_checksums = 0
        self.malformed = 0
        self.sequence_gaps = 0
        self.samples = 0
        self.hello: list[str] | None = None
        self._latest: SensorSample | None = None
        self._lock = threading.Lock()
        self._running = True
        self._thread = threading.Thread(target=self._read, name="sensor-link", daemon=True)
        self._thread.start()

    def send(self, kind: str, *fields: object) -> None:
        self._stream.write(format_line(kind, *fields))

    def start(self, rate_hz: float) -> None:
        self.send("RATE", max(1, round(rate_hz * 2)))  # twice the control rate: a fresh sample every cycle
        self.send("START")

    def stop(self) -> None:
        self.send("STOP")

    def close(self) -> None:
        self._running = False

    def stats(self) -> dict[str, int]:
        return {
            "samples": self.samples,
            "bad_checksums": self.bad_checksums,
            "malformed": self.malformed,
            "sequence_gaps": self.sequence_gaps,
        }

    def latest(self) -> SensorSample:
        """The newest sample, waiting for one up to the stall timeout; a silent stream fails the trial."""
        deadline = time.monotonic() + self.stall_timeout_s
        while True:
            with self._lock:
                sample = self._latest
            now = time.monotonic()
            if sample is not None and now - sample.received <= self.stall_timeout_s:
                return sample
            if now >= deadline:
                raise RobotFault(f"the sensor stream stalled (no sample for {self.stall_timeout_s:g} s)")
            time.sleep(0.005)

    def _read(self) -> None:
        previous_seq: int | None = None
        while self._running:
            try:
                line = self._stream.readline()
            except Exception:
                return
            if not line:
                continue
            try:
                kind, fields = parse_line(line)
                if kind == "HELLO":
                    self.hello = fields
                    continue
                if kind != "S":
                    continue
                sample = parse_sample(fields, time.monotonic())
            except ChecksumError:
                self.bad_checksums += 1
                continue
            except ValueError:  # LineError included: a line of the wrong shape
                self.malformed += 1
                continue
            if previous_seq is not None and sample.seq != previous_seq + 1:
                self.sequence_gaps += 1
            previous_seq = sample.seq
            self.samples += 1
            with self._lock:
                self._latest = sample
