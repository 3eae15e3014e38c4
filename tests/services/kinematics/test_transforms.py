"""Quaternion, matrix and pose helpers against MuJoCo's own routines."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from retamp.errors import InvalidInputError
from services.kinematics import transforms as tf


def random_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_quat_to_matrix_matches_mujoco() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = random_quat(rng)
        expected = np.zeros(9)
        mujoco.mju_quat2Mat(expected, q)
        np.testing.assert_allclose(tf.quat_to_matrix(q), expected.reshape(3, 3), atol=1e-15)
        np.testing.assert_allclose(tf.quat_to_matrix(3.0 * q), expected.reshape(3, 3), atol=1e-15)


@pytest.mark.parametrize(
    "R",
    [np.eye(3), tf.rot_x(math.pi), tf.rot_y(math.pi), tf.rot_z(math.pi), tf.rot_z(0.3) @ tf.rot_x(3.1)],
)
def test_matrix_to_quat_round_trips_every_branch(R: np.ndarray) -> None:
    q = tf.matrix_to_quat(R)
    assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-15
    np.testing.assert_allclose(tf.quat_to_matrix(q), R, atol=1e-15)


def test_random_quat_round_trip_and_sign() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = random_quat(rng)
        back = tf.matrix_to_quat(tf.quat_to_matrix(q))
        np.testing.assert_allclose(back, q if q[0] >= 0 else -q, atol=1e-14)


def test_axis_rotations_and_products() -> None:
    np.testing.assert_allclose(tf.rot_z(0.4), tf.axis_angle_to_matrix((0, 0, 2), 0.4), atol=1e-15)
    np.testing.assert_allclose(tf.rot_y(-1.1), tf.axis_angle_to_matrix((0, 1, 0), -1.1), atol=1e-15)
    np.testing.assert_allclose(
        tf.rot_x(2.0), tf.quat_to_matrix((math.cos(1.0), math.sin(1.0), 0, 0)), atol=1e-15
    )
    rng = np.random.default_rng(2)
    a, b = random_quat(rng), random_quat(rng)
    np.testing.assert_allclose(
        tf.quat_to_matrix(tf.quat_multiply(a, b)), tf.quat_to_matrix(a) @ tf.quat_to_matrix(b), atol=1e-15
    )
    np.testing.assert_allclose(tf.quat_multiply(a, tf.quat_conjugate(a)), [1, 0, 0, 0], atol=1e-15)


def test_pose_matrix_inverse_and_error() -> None:
    rng = np.random.default_rng(3)
    T = tf.pose_to_matrix(rng.uniform(-1, 1, 3), random_quat(rng))
    np.testing.assert_allclose(tf.rigid_inverse(T) @ T, np.eye(4), atol=1e-15)
    np.testing.assert_allclose(tf.compose(T, tf.rigid_inverse(T)), np.eye(4), atol=1e-15)
    pos, quat = tf.matrix_to_pose(T)
    np.testing.assert_allclose(tf.pose_to_matrix(pos, quat), T, atol=1e-15)
    small = tf.homogeneous(tf.rot_x(1e-9), (0.0, 3e-7, 4e-7))
    dp, dr = tf.pose_error(T, T @ small)
    assert dp == pytest.approx(5e-7, rel=1e-6) and dr == pytest.approx(1e-9, rel=1e-6)
    assert tf.rotation_angle(tf.rot_y(math.pi)) == pytest.approx(math.pi)


def test_yaw_and_wrap() -> None:
    for yaw in (-3.0, -0.5, 0.0, 1.2, 3.1):
        assert tf.yaw_of_quat(tf.quat_from_yaw(yaw)) == pytest.approx(yaw, abs=1e-15)
    q = tf.matrix_to_quat(tf.rot_z(0.7) @ tf.rot_y(0.2) @ tf.rot_x(-0.3))
    assert tf.yaw_of_quat(q) == pytest.approx(0.7, abs=1e-14)
    np.testing.assert_allclose(
        tf.wrap_angle([math.pi, -math.pi, 7.0, -0.1]), [-math.pi, -math.pi, 7 - 2 * math.pi, -0.1]
    )


def test_bad_input_is_refused() -> None:
    with pytest.raises(InvalidInputError):
        tf.quat_to_matrix((0, 0, 0, 0))
    with pytest.raises(InvalidInputError):
        tf.pose_to_matrix((0.0, math.nan, 0.0))
    with pytest.raises(InvalidInputError):
        tf.as_pose_matrix(np.eye(3))


def test_pose7_of_a_matrix_is_its_position_and_quaternion() -> None:
    from services.kinematics.transforms import matrix_to_pose, matrix_to_pose7, pose_to_matrix

    T = pose_to_matrix((0.1, -0.4, 0.7), (0.3, -0.5, 0.6, 0.2))
    pos, quat = matrix_to_pose(T)
    assert np.array_equal(matrix_to_pose7(T), np.concatenate([pos, quat]))
