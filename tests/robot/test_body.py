import numpy as np
import pytest
from burrowlab.robot.body import (
    JOINT_LIMIT_DEG,
    MOTOR_NAMES,
    BodyGeometry,
    clip_joint,
    forward_kinematics,
    joint_to_servo,
    servo_to_joint,
)


def test_motor_names_are_yaw_then_pitch_head_first():
    assert tuple(f"yaw_{i}" for i in range(5)) + tuple(f"pitch_{i}" for i in range(5)) == MOTOR_NAMES


def test_clip_to_self_collision_limit():
    angles = np.array([-300, -121, -120, 0, 119.9, 120, 121, 500, 1, -1.0])
    clipped = clip_joint(angles)
    assert clipped.max() == JOINT_LIMIT_DEG and clipped.min() == -JOINT_LIMIT_DEG
    np.testing.assert_array_equal(clipped[[2, 3, 4, 8, 9]], angles[[2, 3, 4, 8, 9]])


def test_servo_degrees_are_joint_plus_180():
    np.testing.assert_allclose(joint_to_servo(np.array([-120, 0, 120])), [60, 180, 300])
    np.testing.assert_allclose(servo_to_joint(joint_to_servo(np.linspace(-120, 120, 7))), np.linspace(-120, 120, 7))


def test_straight_body_lies_along_x():
    pose = forward_kinematics(np.zeros(10))
    np.testing.assert_allclose(pose.joints[:, 0], np.arange(6) * 0.065)
    np.testing.assert_allclose(pose.joints[:, 1:], 0, atol=1e-12)


def test_segment_lengths_are_settings():
    geometry = BodyGeometry(segment_lengths_m=(0.1, 0.2, 0.3, 0.4, 0.5))
    pose = forward_kinematics(np.zeros(10), geometry)
    np.testing.assert_allclose(pose.joints[-1], [1.5, 0, 0], atol=1e-12)


def test_yaw_turns_in_the_horizontal_plane():
    angles = np.zeros(10)
    angles[0] = 90.0  # yaw_0: the whole body turns to +y
    pose = forward_kinematics(angles)
    np.testing.assert_allclose(pose.joints[-1], [0, 0.325, 0], atol=1e-12)


def test_pitch_bends_vertically_nose_down_for_positive_angles():
    angles = np.zeros(10)
    angles[5] = 90.0  # pitch_0
    pose = forward_kinematics(angles)
    np.testing.assert_allclose(pose.joints[-1], [0, 0, -0.325], atol=1e-12)


def test_a_right_angle_at_the_middle_joint():
    angles = np.zeros(10)
    angles[2] = 90.0  # yaw_2: segments 2..4 point along +y
    pose = forward_kinematics(angles)
    np.testing.assert_allclose(pose.joints[2], [0.13, 0, 0], atol=1e-12)
    np.testing.assert_allclose(pose.joints[-1], [0.13, 0.195, 0], atol=1e-12)


def test_axis_order_matters():
    angles = np.zeros(10)
    angles[0] = angles[5] = 90.0
    pitch_first = forward_kinematics(angles, BodyGeometry(axis_order="pitch_yaw"))
    yaw_first = forward_kinematics(angles, BodyGeometry(axis_order="yaw_pitch"))
    np.testing.assert_allclose(pitch_first.directions[0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(yaw_first.directions[0], [0, 0, -1], atol=1e-12)


def test_rotations_stay_orthonormal_and_segments_keep_their_length():
    rng = np.random.default_rng(1)
    pose = forward_kinematics(rng.uniform(-120, 120, 10))
    for rotation in pose.rotations:
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(np.diff(pose.joints, axis=0), axis=1), 0.065)


def test_geometry_rejects_bad_lengths():
    with pytest.raises(ValueError):
        BodyGeometry(segment_lengths_m=(0.065,) * 4)
    with pytest.raises(ValueError):
        BodyGeometry(segment_lengths_m=(0.065, 0.065, 0.0, 0.065, 0.065))
