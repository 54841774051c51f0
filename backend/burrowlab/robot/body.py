"""The snake's body: motor naming, joint limits, servo units and forward kinematics.

Angles are joint angles in degrees with 0 = straight, ordered as ``MOTOR_NAMES``: the five yaw motors
(segment 0 = head .. 4 = tail) followed by the five pitch motors. Servo degrees (the paper's planner
units, 0..360) are joint degrees + 180.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

N_SEGMENTS = 5
YAW_NAMES = tuple(f"yaw_{s}" for s in range(N_SEGMENTS))
PITCH_NAMES = tuple(f"pitch_{s}" for s in range(N_SEGMENTS))
MOTOR_NAMES: tuple[str, ...] = YAW_NAMES + PITCH_NAMES
N_MOTORS = len(MOTOR_NAMES)
YAW = slice(0, N_SEGMENTS)
PITCH = slice(N_SEGMENTS, N_MOTORS)

JOINT_LIMIT_DEG = 120.0  # beyond this the links collide with each other
SERVO_OFFSET_DEG = 180.0

AxisOrder = Literal["pitch_yaw", "yaw_pitch"]


def clip_joint(angles_deg: np.ndarray) -> np.ndarray:
    """Clip joint angles to the self-collision limit (±120°)."""
    return np.clip(angles_deg, -JOINT_LIMIT_DEG, JOINT_LIMIT_DEG)


def joint_to_servo(angles_deg: np.ndarray) -> np.ndarray:
    return np.asarray(angles_deg, dtype=float) + SERVO_OFFSET_DEG


def servo_to_joint(servo_deg: np.ndarray) -> np.ndarray:
    return np.asarray(servo_deg, dtype=float) - SERVO_OFFSET_DEG


@dataclass(frozen=True)
class BodyGeometry:
    """Segment lengths (head first) and the order in which each segment's two joints act.

    ``pitch_yaw`` means T_{k+1} = T_k · R_y(pitch_k) · R_z(yaw_k) · Tr(L_k, 0, 0), as in DESIGN.md.
    """

    segment_lengths_m: tuple[float, ...] = (0.065,) * N_SEGMENTS
    axis_order: AxisOrder = "pitch_yaw"

    def __post_init__(self) -> None:
        if len(self.segment_lengths_m) != N_SEGMENTS:
            raise ValueError(f"need {N_SEGMENTS} segment lengths, got {len(self.segment_lengths_m)}")
        if any(not (length > 0) for length in self.segment_lengths_m):
            raise ValueError("segment lengths must be positive")


def rot_y(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Pose:
    """The body in its own frame: head joint at the origin, the straight body along +x, z up."""

    joints: np.ndarray  # (6, 3): segment start points, then the tail tip
    rotations: np.ndarray  # (5, 3, 3): orientation of each segment (its x axis points along it)

    @property
    def midpoints(self) -> np.ndarray:
        return 0.5 * (self.joints[:-1] + self.joints[1:])

    @property
    def directions(self) -> np.ndarray:
        return self.rotations[:, :, 0]


def forward_kinematics(angles_deg: np.ndarray, geometry: BodyGeometry | None = None) -> Pose:
    """Pose of the five segments for joint angles (degrees, ``MOTOR_NAMES`` order)."""
    geometry = geometry or BodyGeometry()
    q = np.radians(np.asarray(angles_deg, dtype=float))
    yaw, pitch = q[YAW], q[PITCH]
    rotation = np.eye(3)
    position = np.zeros(3)
    joints = np.empty((N_SEGMENTS + 1, 3))
    rotations = np.empty((N_SEGMENTS, 3, 3))
    joints[0] = position
    for s in range(N_SEGMENTS):
        if geometry.axis_order == "pitch_yaw":
            rotation = rotation @ rot_y(pitch[s]) @ rot_z(yaw[s])
        else:
            rotation = rotation @ rot_z(yaw[s]) @ rot_y(pitch[s])
        rotations[s] = rotation
        position = position + rotation[:, 0] * geometry.segment_lengths_m[s]
        joints[s + 1] = position
    return Pose(joints=joints, rotations=rotations)
