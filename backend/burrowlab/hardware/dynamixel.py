"""The real robot: ten 2XL430 axes over dynamixel-sdk (classic API, Protocol 2.0) and the sensor board's stream.

Each control cycle is one GroupSyncWrite of the ten goal positions and one GroupSyncRead of an indirect block that
holds, per axis, present position, load, hardware error, moving, voltage and temperature (GroupSyncRead drops each
servo's error byte, so the error register travels in the block). Angles convert exactly: tick =
round(servo_deg · 4096 / 360), clamped to the ±120° limits before anything is sent. A read that times out or comes
back corrupt is retried a bounded number of times, then the trial fails naming the motor; a hardware alert turns
torque off on every motor (broadcast) and latches until ``reboot``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from burrowlab.hardware import control_table as reg
from burrowlab.hardware.protocol import Reading, RobotFault
from burrowlab.robot.body import JOINT_LIMIT_DEG, MOTOR_NAMES, N_SEGMENTS, SERVO_OFFSET_DEG

log = logging.getLogger(__name__)

TICKS_PER_DEG = 4096 / 360
LOW_TICK = round((SERVO_OFFSET_DEG - JOINT_LIMIT_DEG) * TICKS_PER_DEG)  # 683
HIGH_TICK = round((SERVO_OFFSET_DEG + JOINT_LIMIT_DEG) * TICKS_PER_DEG)  # 3413
BROADCAST = 0xFE
# The indirect block, in order: (register, size).
BLOCK = (
    (reg.PRESENT_POSITION, 4),
    (reg.PRESENT_LOAD, 2),
    (reg.HARDWARE_ERROR, 1),
    (reg.MOVING, 1),
    (reg.PRESENT_VOLTAGE, 2),
    (reg.PRESENT_TEMPERATURE, 1),
)
BLOCK_SIZE = sum(size for _, size in BLOCK)
ERROR_BITS = {0: "input voltage", 2: "overheating", 3: "motor encoder", 4: "electrical shock", 5: "overload"}


def default_motor_ids() -> dict[str, int]:
    """Segment s: pitch id 2s+1, yaw id 2s+2."""
    ids = {f"pitch_{s}": 2 * s + 1 for s in range(N_SEGMENTS)}
    ids.update({f"yaw_{s}": 2 * s + 2 for s in range(N_SEGMENTS)})
    return ids


def joint_to_ticks(angles_deg: np.ndarray) -> np.ndarray:
    clipped = np.clip(np.asarray(angles_deg, dtype=float), -JOINT_LIMIT_DEG, JOINT_LIMIT_DEG)
    return np.clip(np.round((clipped + SERVO_OFFSET_DEG) * TICKS_PER_DEG), LOW_TICK, HIGH_TICK).astype(int)


def ticks_to_joint(ticks: np.ndarray) -> np.ndarray:
    return np.asarray(ticks, dtype=float) / TICKS_PER_DEG - SERVO_OFFSET_DEG


def motion_profile(rate_hz: float) -> tuple[int, int, int]:
    """Profile velocity, profile acceleration and bus watchdog for a trial's rate.

    Full speed (61 rpm), reached within a quarter of a control period, so a command is followed as fast as the servo
    can; the watchdog stops the servos if the host goes silent for three periods (at most 2.54 s).
    """
    period_min = 1.0 / rate_hz / 60.0
    velocity = round(61 / 0.229)  # 0.229 rpm per unit
    acceleration = max(1, min(32767, round(61 / (period_min / 4) / 214.577)))  # 214.577 rev/min² per unit
    watchdog = max(1, min(127, int(np.ceil(3.0 / rate_hz / 0.02))))  # 20 ms per unit
    return velocity, acceleration, watchdog


def describe_error(bits: int) -> str:
    return ", ".join(name for bit, name in ERROR_BITS.items() if bits & (1 << bit)) or f"bits {bits:#04x}"


@dataclass
class Alert:
    motor: str
    servo_id: int
    bits: int
    description: str = field(init=False)

    def __post_init__(self) -> None:
        self.description = describe_error(self.bits)


class DynamixelRobot:
    kind = "dynamixel"
    time_scale = 1.0  # real servos run in real time

    def __init__(
        self,
        *,
        port: str,
        baud: int = 1_000_000,
        sensor_port: str | None = None,
        motor_ids: dict[str, int] | None = None,
        retries: int = 3,
        sensor_stall_s: float = 1.0,
    ) -> None:
        self.port_name, self.baud, self.sensor_port = port, baud, sensor_port
        self.motor_ids = motor_ids or default_motor_ids()
        self.ids = [self.motor_ids[name] for name in MOTOR_NAMES]
        self.retries = retries
        self.sensor_stall_s = sensor_stall_s
        self.alert: Alert | None = None
        self._port = None
        self._packets = None
        self._link = None
        self._sensor_serial = None
        self._last_health: dict[str, float] = {}
        self._torque_off = False

    # -- connection ------------------------------------------------------------------------------------------

    def connect(self) -> None:
        from dynamixel_sdk import PacketHandler, PortHandler

        port = PortHandler(self.port_name)
        if not port.openPort() or not port.setBaudRate(self.baud):
            raise RobotFault(f"cannot open the servo bus at {self.port_name} ({self.baud} baud)")
        self._port, self._packets = port, PacketHandler(2.0)
        for name, servo_id in zip(MOTOR_NAMES, self.ids, strict=True):
            model = self._retry(f"ping motor {name} (id {servo_id})", lambda i=servo_id: self._packets.ping(port, i))
            if model != reg.MODEL_2XL430:
                raise RobotFault(f"motor {name} (id {servo_id}) is model {model}, expected {reg.MODEL_2XL430} (2XL430)")
        for servo_id in self.ids:
            self._configure(servo_id)
        if self.sensor_port:
            import serial

            from burrowlab.hardware.sensorlink import SensorLink

            self._sensor_serial = serial.Serial(self.sensor_port, timeout=0.2)
            self._link = SensorLink(self._sensor_serial, stall_timeout_s=self.sensor_stall_s)

    def _configure(self, servo_id: int) -> None:
        port, packets = self._port, self._packets
        writes = [
            (1, reg.TORQUE_ENABLE, 0),
            (1, reg.OPERATING_MODE, 3),
            (4, reg.MIN_POSITION_LIMIT, LOW_TICK),
            (4, reg.MAX_POSITION_LIMIT, HIGH_TICK),
            (1, reg.RETURN_DELAY, 0),
        ]
        offset = 0
        for register, size in BLOCK:
            for byte in range(size):
                writes.append((2, reg.INDIRECT_ADDRESS + 2 * (offset + byte), register + byte))
            offset += size
        writes.append((1, reg.TORQUE_ENABLE, 1))
        for size, address, value in writes:
            write = {1: packets.write1ByteTxRx, 2: packets.write2ByteTxRx, 4: packets.write4ByteTxRx}[size]
            self._retry(
                f"configure id {servo_id} @{address}", lambda w=write, a=address, v=value: w(port, servo_id, a, v)
            )

    def _retry(self, what: str, call):  # type: ignore[no-untyped-def]
        """Call an SDK request until a valid reply (pings and reads give value, result, error; writes omit value)."""
        from dynamixel_sdk import COMM_SUCCESS

        result = None
        for _ in range(self.retries):
            reply = call()
            value, result, error = reply if len(reply) == 3 else (None, *reply)
            if result == COMM_SUCCESS:
                if error & 0x7F:
                    raise RobotFault(f"{what}: the servo refused it (error {error:#04x})")
                return value
        raise RobotFault(f"{what}: no valid reply after {self.retries} tries ({self._packets.getTxRxResult(result)})")

    # -- the robot protocol ----------------------------------------------------------------------------------

    def start_trial(self, *, seed: int, rate_hz: float) -> None:
        if self._port is None:
            self.connect()
        if self.alert is not None:
            a = self.alert
            raise RobotFault(f"motor {a.motor} (id {a.servo_id}) raised {a.description}; reboot the robot first")
        velocity, acceleration, watchdog = motion_profile(rate_hz)
        for servo_id in self.ids:
            for size, address, value in (
                (4, reg.PROFILE_VELOCITY, velocity),
                (4, reg.PROFILE_ACCELERATION, acceleration),
                (1, reg.BUS_WATCHDOG, 0),  # a watchdog that has fired must be cleared before it is set again
                (1, reg.BUS_WATCHDOG, watchdog),
            ):
                write = self._packets.write4ByteTxRx if size == 4 else self._packets.write1ByteTxRx
                self._retry(
                    f"profile id {servo_id}", lambda w=write, i=servo_id, a=address, v=value: w(self._port, i, a, v)
                )
        if self._torque_off:
            for servo_id in self.ids:
                self._retry(
                    f"torque on id {servo_id}",
                    lambda i=servo_id: self._packets.write1ByteTxRx(self._port, i, reg.TORQUE_ENABLE, 1),
                )
            self._torque_off = False
        if self._link is not None:
            self._link.start(rate_hz)

    def move(self, goal_deg: np.ndarray) -> None:
        from dynamixel_sdk import COMM_SUCCESS, GroupSyncWrite

        writer = GroupSyncWrite(self._port, self._packets, reg.GOAL_POSITION, 4)
        for servo_id, tick in zip(self.ids, joint_to_ticks(goal_deg), strict=True):
            writer.addParam(servo_id, list(int(tick).to_bytes(4, "little")))
        if writer.txPacket() != COMM_SUCCESS:
            raise RobotFault("the goal positions could not be sent on the servo bus")

    def advance_to(self, t_s: float) -> None:
        """Real time passes by itself."""

    def read(self) -> Reading:
        from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead

        reader = GroupSyncRead(self._port, self._packets, reg.INDIRECT_DATA, BLOCK_SIZE)
        for servo_id in self.ids:
            reader.addParam(servo_id)
        for _ in range(self.retries):
            result = reader.txRxPacket()
            missing = [i for i in self.ids if not reader.isAvailable(i, reg.INDIRECT_DATA, BLOCK_SIZE)]
            if result == COMM_SUCCESS and not missing:
                break
        else:
            raise RobotFault(f"{self._silent_motor()} did not answer a sync read after {self.retries} tries")
        values = {}
        for servo_id in self.ids:
            offset, fields = reg.INDIRECT_DATA, {}
            for register, size in BLOCK:
                fields[register] = reader.getData(servo_id, offset, size)
                offset += size
            values[servo_id] = fields
        for name, servo_id in zip(MOTOR_NAMES, self.ids, strict=True):
            bits = values[servo_id][reg.HARDWARE_ERROR]
            if bits:
                self._latch(Alert(name, servo_id, bits))
        positions = ticks_to_joint([values[i][reg.PRESENT_POSITION] for i in self.ids])
        loads = [
            abs(int.from_bytes(values[i][reg.PRESENT_LOAD].to_bytes(2, "little"), "little", signed=True)) / 10
            for i in self.ids
        ]
        extras = {
            "max_load_pct": max(loads),
            "min_voltage_v": min(values[i][reg.PRESENT_VOLTAGE] for i in self.ids) / 10,
            "max_temperature_c": float(max(values[i][reg.PRESENT_TEMPERATURE] for i in self.ids)),
        }
        self._last_health = extras
        if self._link is None:
            raise RobotFault("no sensor board configured (BURROWLAB_SENSOR_PORT): heights cannot be measured")
        sample = self._link.latest()
        return Reading(
            t_s=0.0,
            positions_deg=positions,
            fields_ut=sample.fields_ut,
            quaternion_wxyz=sample.quaternion_wxyz,
            accel_m_s2=sample.accel_m_s2,
            gyro_rad_s=sample.gyro_rad_s,
            extras=extras,
        )

    def _silent_motor(self) -> str:
        """One failed sync read fails for every id; ask each axis alone to find the one that is silent."""
        from dynamixel_sdk import COMM_SUCCESS

        silent = []
        for name, servo_id in zip(MOTOR_NAMES, self.ids, strict=True):
            _, result, _ = self._packets.read1ByteTxRx(self._port, servo_id, reg.HARDWARE_ERROR)
            if result != COMM_SUCCESS:
                silent.append(f"{name} (id {servo_id})")
        return "motor " + ", ".join(silent) if silent else "the servo bus (every motor answers alone)"

    def inspect_motors(self) -> list[dict]:
        """One row per axis, each read alone: for a lab member checking the robot (``burrowlab hardware check``)."""
        rows = []
        for name, servo_id in zip(MOTOR_NAMES, self.ids, strict=True):
            model, _, _ = self._packets.ping(self._port, servo_id)
            position, _, _ = self._packets.read4ByteTxRx(self._port, servo_id, reg.PRESENT_POSITION)
            voltage, _, _ = self._packets.read2ByteTxRx(self._port, servo_id, reg.PRESENT_VOLTAGE)
            temperature, _, _ = self._packets.read1ByteTxRx(self._port, servo_id, reg.PRESENT_TEMPERATURE)
            bits, _, _ = self._packets.read1ByteTxRx(self._port, servo_id, reg.HARDWARE_ERROR)
            rows.append(
                {
                    "motor": name,
                    "id": servo_id,
                    "model": model,
                    "position_deg": float(ticks_to_joint(position)),
                    "voltage_v": voltage / 10,
                    "temperature_c": temperature,
                    "errors": describe_error(bits) if bits else "",
                }
            )
        return rows

    def sensor_stats(self) -> dict[str, int] | None:
        return self._link.stats() if self._link is not None else None

    def sensor_heights(self, rate_hz: float = 10.0, k: float = 8333.0) -> np.ndarray:
        """Stream briefly and return the head, middle and tail heights (cm) of the newest sample."""
        if self._link is None:
            raise RobotFault("no sensor board configured (BURROWLAB_SENSOR_PORT)")
        self._link.start(rate_hz)
        try:
            return k / np.linalg.norm(self._link.latest().fields_ut, axis=1)
        finally:
            self._link.stop()

    def _latch(self, alert: Alert) -> None:
        self.alert = alert
        self._packets.write1ByteTxOnly(self._port, BROADCAST, reg.TORQUE_ENABLE, 0)
        log.error(
            "motor %s (id %d) raised %s: torque off on every motor", alert.motor, alert.servo_id, alert.description
        )
        raise RobotFault(f"motor {alert.motor} (id {alert.servo_id}) raised a hardware error: {alert.description}")

    def reboot(self) -> None:
        """Reboot every axis (clears a latched alert), then apply the settings again."""
        for servo_id in self.ids:
            self._retry(f"reboot id {servo_id}", lambda i=servo_id: self._packets.reboot(self._port, i))
        for servo_id in self.ids:
            self._configure(servo_id)
        self.alert = None

    def end_trial(self) -> None:
        if self._link is not None:
            self._link.stop()

    def emergency_stop(self) -> None:
        if self._port is not None:
            self._packets.write1ByteTxOnly(self._port, BROADCAST, reg.TORQUE_ENABLE, 0)
            self._torque_off = True

    def close(self) -> None:
        if self._port is not None:
            self._packets.write1ByteTxOnly(self._port, BROADCAST, reg.TORQUE_ENABLE, 0)
            self._port.closePort()
            self._port = None
        if self._link is not None:
            self._link.close()
            self._sensor_serial.close()
            self._link = None
