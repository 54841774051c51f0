"""A DYNAMIXEL Protocol 2.0 bus on a pseudo-terminal: 2XL430 axes with control tables, motion and faults.

No maintained Protocol 2.0 emulator exists, so this one lets the real adapter (dynamixel-sdk) be tested here:
ping, read, write, reboot, sync read and sync write; per-id control tables with the EEPROM lock (addresses below
64 are read-only while torque is on) and position-limit checks; the present position moves toward the goal at the
servo's speed; indirect addresses map registers into one block; and faults can be injected per id (no reply, a
corrupt reply, a hardware alert such as overload).
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
import tty
from dataclasses import dataclass, field

from burrowlab.hardware import protocol2 as p2
from burrowlab.hardware.control_table import (
    EEPROM_END,
    FIRMWARE_VERSION,
    GOAL_POSITION,
    HARDWARE_ERROR,
    ID,
    INDIRECT_ADDRESS,
    INDIRECT_DATA,
    MAX_POSITION_LIMIT,
    MIN_POSITION_LIMIT,
    MODEL_2XL430,
    MODEL_NUMBER,
    MOVING,
    N_INDIRECT,
    OPERATING_MODE,
    OVERLOAD_BIT,
    PRESENT_POSITION,
    PRESENT_TEMPERATURE,
    PRESENT_VOLTAGE,
    PROFILE_VELOCITY,
    RETURN_DELAY,
    TORQUE_ENABLE,
)

FIRMWARE = 46
TABLE_SIZE = 700
NO_LOAD_SPEED_TICKS_S = 61 / 60 * 4096  # 61 rpm


@dataclass
class Servo:
    servo_id: int
    table: bytearray = field(default_factory=lambda: bytearray(TABLE_SIZE))
    last_motion: float = field(default_factory=time.monotonic)

    def __post_init__(self) -> None:
        self.put(MODEL_NUMBER, 2, MODEL_2XL430)
        self.put(FIRMWARE_VERSION, 1, FIRMWARE)
        self.put(ID, 1, self.servo_id)
        self.put(RETURN_DELAY, 1, 250)
        self.put(OPERATING_MODE, 1, 3)
        self.put(MAX_POSITION_LIMIT, 4, 4095)
        self.put(MIN_POSITION_LIMIT, 4, 0)
        self.put(GOAL_POSITION, 4, 2048)
        self.put(PRESENT_POSITION, 4, 2048)
        self.put(PRESENT_VOLTAGE, 2, 120)
        self.put(PRESENT_TEMPERATURE, 1, 31)
        for i in range(N_INDIRECT):
            self.put(INDIRECT_ADDRESS + 2 * i, 2, INDIRECT_DATA + i)

    def get(self, address: int, size: int, signed: bool = False) -> int:
        return int.from_bytes(self.table[address : address + size], "little", signed=signed)

    def put(self, address: int, size: int, value: int) -> None:
        self.table[address : address + size] = int(value).to_bytes(size, "little", signed=value < 0)

    def move(self, now: float) -> None:
        """Advance the present position toward the goal at the profile velocity (or full speed)."""
        dt, self.last_motion = now - self.last_motion, now
        if not self.get(TORQUE_ENABLE, 1) or self.get(HARDWARE_ERROR, 1):
            self.put(MOVING, 1, 0)
            return
        velocity = self.get(PROFILE_VELOCITY, 4)  # 0.229 rpm per unit; 0 = as fast as it can
        speed = NO_LOAD_SPEED_TICKS_S if velocity == 0 else min(NO_LOAD_SPEED_TICKS_S, velocity * 0.229 / 60 * 4096)
        present, goal = self.get(PRESENT_POSITION, 4, signed=True), self.get(GOAL_POSITION, 4, signed=True)
        step = max(-speed * dt, min(speed * dt, goal - present))
        self.put(PRESENT_POSITION, 4, round(present + step))
        self.put(MOVING, 1, int(abs(goal - present) > 1))

    def read(self, address: int, size: int) -> bytes:
        out = bytearray(self.table[address : address + size])
        for offset in range(size):  # indirect data: each byte mirrors the register its address names
            slot = address + offset - INDIRECT_DATA
            if 0 <= slot < N_INDIRECT:
                out[offset] = self.table[self.get(INDIRECT_ADDRESS + 2 * slot, 2)]
        return bytes(out)

    def write(self, address: int, data: bytes) -> int:
        """Apply a write; the error code of the status reply (0 when accepted)."""
        if address + len(data) > TABLE_SIZE:
            return p2.DATA_LENGTH_ERROR
        if address < EEPROM_END and self.get(TORQUE_ENABLE, 1):
            return p2.ACCESS_ERROR  # the EEPROM is locked while torque is on
        if address <= GOAL_POSITION < address + len(data) and len(data) >= GOAL_POSITION - address + 4:
            goal = int.from_bytes(data[GOAL_POSITION - address : GOAL_POSITION - address + 4], "little", signed=True)
            if not self.get(MIN_POSITION_LIMIT, 4) <= goal <= self.get(MAX_POSITION_LIMIT, 4):
                return p2.DATA_LIMIT_ERROR
        self.table[address : address + len(data)] = data
        return 0


@dataclass
class Fault:
    kind: str  # "timeout" (no reply), "corrupt" (bad CRC), "overload" (hardware alert)
    remaining: int | None = None  # replies it affects; None = until cleared


class ServoBusEmulator:
    """Servos on a pseudo-terminal; ``device`` is the path a PortHandler opens."""

    def __init__(self, ids: list[int]) -> None:
        self.servos = {i: Servo(i) for i in ids}
        self.faults: dict[int, Fault] = {}
        self.reader = p2.PacketReader()
        self.packets_seen = 0
        self._lock = threading.Lock()
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.device = os.ttyname(self._slave)
        self._running = True
        self._thread = threading.Thread(target=self._serve, name="dxl-emulator", daemon=True)
        self._thread.start()

    def inject(self, servo_id: int, kind: str, count: int | None = None) -> None:
        with self._lock:
            self.faults[servo_id] = Fault(kind, count)
            if kind == "overload":
                self.servos[servo_id].put(HARDWARE_ERROR, 1, OVERLOAD_BIT)

    def clear_faults(self) -> None:
        with self._lock:
            self.faults.clear()

    def close(self) -> None:
        self._running = False
        for fd in (self._slave, self._master):
            with contextlib.suppress(OSError):
                os.close(fd)

    def _serve(self) -> None:
        while self._running:
            try:
                data = os.read(self._master, 4096)
            except OSError:
                return
            for packet in self.reader.feed(data):
                self.packets_seen += 1
                with self._lock:
                    replies = self._handle(packet)
                for reply in replies:
                    try:
                        os.write(self._master, reply)
                    except OSError:
                        return

    def _status(self, servo: Servo, error: int, params: bytes = b"") -> bytes | None:
        fault = self.faults.get(servo.servo_id)
        if servo.get(HARDWARE_ERROR, 1):
            error |= p2.ALERT
        if fault is not None and fault.remaining is not None:
            fault.remaining -= 1
            if fault.remaining < 0:
                del self.faults[servo.servo_id]
                fault = None
        if fault is not None and fault.kind == "timeout":
            return None
        reply = p2.build_status(servo.servo_id, error, params)
        if fault is not None and fault.kind == "corrupt":
            reply = reply[:-1] + bytes([reply[-1] ^ 0xFF])
        return reply

    def _handle(self, packet: p2.Packet) -> list[bytes]:
        now = time.monotonic()
        for servo in self.servos.values():
            servo.move(now)
        targets = (
            list(self.servos.values())
            if packet.servo_id == p2.BROADCAST_ID
            else ([self.servos[packet.servo_id]] if packet.servo_id in self.servos else [])
        )
        replies: list[bytes | None] = []
        params = packet.params
        if packet.instruction == p2.PING:
            replies = [self._status(s, 0, s.read(MODEL_NUMBER, 2) + s.read(FIRMWARE_VERSION, 1)) for s in targets]
        elif packet.instruction == p2.READ and len(params) == 4:
            address, size = int.from_bytes(params[:2], "little"), int.from_bytes(params[2:], "little")
            replies = [self._status(s, 0, s.read(address, size)) for s in targets]
        elif packet.instruction == p2.WRITE and len(params) >= 2:
            address = int.from_bytes(params[:2], "little")
            for servo in targets:
                error = servo.write(address, params[2:])
                if packet.servo_id != p2.BROADCAST_ID:
                    replies.append(self._status(servo, error))
        elif packet.instruction == p2.REBOOT:
            for servo in targets:
                servo.put(HARDWARE_ERROR, 1, 0)
                servo.put(TORQUE_ENABLE, 1, 0)
                self.faults.pop(servo.servo_id, None)
                if packet.servo_id != p2.BROADCAST_ID:
                    replies.append(self._status(servo, 0))
        elif packet.instruction == p2.SYNC_READ and len(params) >= 4:
            address, size = int.from_bytes(params[:2], "little"), int.from_bytes(params[2:4], "little")
            replies = [
                self._status(self.servos[i], 0, self.servos[i].read(address, size))
                for i in params[4:]
                if i in self.servos
            ]
        elif packet.instruction == p2.SYNC_WRITE and len(params) >= 4:
            address, size = int.from_bytes(params[:2], "little"), int.from_bytes(params[2:4], "little")
            body = params[4:]
            for offset in range(0, len(body) - size, size + 1):
                servo = self.servos.get(body[offset])
                if servo is not None:
                    servo.write(address, body[offset + 1 : offset + 1 + size])
        elif targets:
            replies = [self._status(s, p2.INSTRUCTION_ERROR) for s in targets]
        return [r for r in replies if r is not None]


class SensorBoardEmulator:
    """The OpenRB-150 sensor sketch on a pseudo-terminal: answers the host's commands and, once started, streams
    ``$S`` lines at the commanded rate with fields for the heights that ``heights_cm()`` gives (H = 8333/||B||)."""

    def __init__(self, heights_cm=lambda: (40.0, 40.0, 40.0), k: float = 8333.0) -> None:  # type: ignore[no-untyped-def]
        from burrowlab.hardware import sensorlink

        self._link = sensorlink
        self.heights_cm = heights_cm
        self.k = k
        self.rate_hz = 50.0
        self.streaming = False
        self.corrupt_next = 0
        self.paused = False  # stop sending while still "on": a stalled stream
        self._seq = 0
        self._started = time.monotonic()
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.device = os.ttyname(self._slave)
        self._running = True
        self._write(sensorlink.format_line("HELLO", "burrowlab-sensors", 1))
        threading.Thread(target=self._commands, name="sensor-emulator-rx", daemon=True).start()
        threading.Thread(target=self._stream, name="sensor-emulator-tx", daemon=True).start()

    def _write(self, data: bytes) -> None:
        with contextlib.suppress(OSError):
            os.write(self._master, data)

    def _commands(self) -> None:
        buffer = b""
        while self._running:
            try:
                buffer += os.read(self._master, 1024)
            except OSError:
                return
            while b"\n" in buffer:
                line, buffer = buffer.split(b"\n", 1)
                try:
                    kind, fields = self._link.parse_line(line)
                except self._link.LineError:
                    continue
                if kind == "RATE" and fields:
                    self.rate_hz = max(1.0, float(fields[0]))
                elif kind == "START":
                    self.streaming = True
                elif kind == "STOP":
                    self.streaming = False
                elif kind == "PING" and fields:
                    self._write(self._link.format_line("PONG", fields[0]))

    def _stream(self) -> None:
        while self._running:
            time.sleep(1.0 / self.rate_hz)
            if not self.streaming or self.paused:
                continue
            self._seq += 1
            norms = [self.k / h for h in self.heights_cm()]
            fields = [
                self._seq,
                round((time.monotonic() - self._started) * 1000),
                1.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                9.81,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                -norms[0],
                3,
                0.0,
                0.0,
                -norms[1],
                0.0,
                0.0,
                -norms[2],
                0,
            ]
            line = self._link.format_line("S", *fields)
            if self.corrupt_next:
                self.corrupt_next -= 1
                line = line.replace(b"*", b"0*", 1)
            self._write(line)

    def close(self) -> None:
        self._running = False
        for fd in (self._slave, self._master):
            with contextlib.suppress(OSError):
                os.close(fd)


class EmulatedRig:
    """Both emulators coupled to the simulator: the bed sees the emulated servos' positions, the sensor board
    reports the simulated sensors' heights. ``burrowlab hardware emulate`` runs one."""

    def __init__(self, ids: list[int], *, motor_order: list[int], seed: int = 0) -> None:
        from burrowlab.robot.seeding import trial_streams
        from burrowlab.sim import Bed, BurrowSim, SimParams

        streams = trial_streams(seed)
        self.sim = BurrowSim(bed=Bed.draw(SimParams(), streams.bed), noise=streams.noise)
        self._order = motor_order  # servo ids in MOTOR_NAMES order
        self._heights = (61.0, 61.0, 61.0)
        self.bus = ServoBusEmulator(ids)
        self.board = SensorBoardEmulator(lambda: self._heights)
        self._running = True
        self._started = time.monotonic()
        threading.Thread(target=self._couple, name="rig", daemon=True).start()

    def _couple(self) -> None:
        while self._running:
            time.sleep(0.02)
            ticks = [self.bus.servos[i].get(PRESENT_POSITION, 4, signed=True) for i in self._order]
            self.sim.set_goal([t * 360 / 4096 - 180 for t in ticks])
            self.sim.advance_to(time.monotonic() - self._started)
            self._heights = tuple(float(h) for h in self.sim.read().sensor_heights_cm)

    def close(self) -> None:
        self._running = False
        self.board.close()
        self.bus.close()
