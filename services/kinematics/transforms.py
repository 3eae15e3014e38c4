"""Rigid-body transforms with numpy: quaternions (w, x, y, z), rotation matrices, 4×4 homogeneous poses.

Conventions: a quaternion is ``(w, x, y, z)`` as in MuJoCo and the schemas; a pose ``T_a_b`` is the 4×4
matrix that maps coordinates in frame ``b`` to frame ``a`` (``p_a = T_a_b @ p_b``), so poses chain as
``T_a_c = T_a_b @ T_b_c``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from retamp.errors import InvalidInputError

Array = NDArray[np.float64]


def _vector(values: ArrayLike, n: int, what: str) -> Array:
    v = np.asarray(values, dtype=np.float64)
    if v.shape != (n,):
        raise InvalidInputError(f"{what} must have shape ({n},), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidInputError(f"{what} must be finite, got {v.tolist()}")
    return v


def as_pose_matrix(T: ArrayLike, what: str = "pose") -> Array:
    """``T`` as a finite float 4×4 array (a copy); refuses other shapes and non-finite entries."""
    M = np.array(T, dtype=np.float64)
    if M.shape != (4, 4):
        raise InvalidInputError(f"{what} must be a 4x4 homogeneous matrix, got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise InvalidInputError(f"{what} must be finite")
    return M


def normalize_quat(quat: ArrayLike) -> Array:
    """The unit quaternion along ``quat``; a zero quaternion is refused."""
    q = _vector(quat, 4, "quaternion")
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:
        raise InvalidInputError("quaternion has zero length; give (w, x, y, z) with a non-zero norm")
    return q / norm


def quat_to_matrix(quat: ArrayLike) -> Array:
    """Rotation matrix of the quaternion ``(w, x, y, z)`` (normalised first)."""
    w, x, y, z = normalize_quat(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: ArrayLike) -> Array:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix, with ``w >= 0`` (Shepperd's method)."""
    M = np.asarray(R, dtype=np.float64)
    if M.shape != (3, 3):
        raise InvalidInputError(f"rotation must have shape (3, 3), got {M.shape}")
    trace = M[0, 0] + M[1, 1] + M[2, 2]
    if trace > max(M[0, 0], M[1, 1], M[2, 2]):
        s = 2.0 * math.sqrt(1.0 + trace)
        q = np.array([0.25 * s, (M[2, 1] - M[1, 2]) / s, (M[0, 2] - M[2, 0]) / s, (M[1, 0] - M[0, 1]) / s])
    elif M[0, 0] >= M[1, 1] and M[0, 0] >= M[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + M[0, 0] - M[1, 1] - M[2, 2], 0.0))
        q = np.array([(M[2, 1] - M[1, 2]) / s, 0.25 * s, (M[0, 1] + M[1, 0]) / s, (M[0, 2] + M[2, 0]) / s])
    elif M[1, 1] >= M[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 - M[0, 0] + M[1, 1] - M[2, 2], 0.0))
        q = np.array([(M[0, 2] - M[2, 0]) / s, (M[0, 1] + M[1, 0]) / s, 0.25 * s, (M[1, 2] + M[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(max(1.0 - M[0, 0] - M[1, 1] + M[2, 2], 0.0))
        q = np.array([(M[1, 0] - M[0, 1]) / s, (M[0, 2] + M[2, 0]) / s, (M[1, 2] + M[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def quat_multiply(a: ArrayLike, b: ArrayLike) -> Array:
    """Hamilton product ``a ⊗ b`` (the rotation ``b`` followed, in the outer frame, by ``a``)."""
    aw, ax, ay, az = _vector(a, 4, "quaternion")
    bw, bx, by, bz = _vector(b, 4, "quaternion")
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_conjugate(quat: ArrayLike) -> Array:
    """The conjugate ``(w, -x, -y, -z)``: the inverse rotation of a unit quaternion."""
    w, x, y, z = _vector(quat, 4, "quaternion")
    return np.array([w, -x, -y, -z])


def rot_x(angle: float) -> Array:
    """Rotation by ``angle`` (rad) about the x axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> Array:
    """Rotation by ``angle`` (rad) about the y axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> Array:
    """Rotation by ``angle`` (rad) about the z axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def axis_angle_to_matrix(axis: ArrayLike, angle: float) -> Array:
    """Rotation by ``angle`` (rad) about ``axis`` (normalised first; Rodrigues' formula)."""
    a = _vector(axis, 3, "axis")
    norm = float(np.linalg.norm(a))
    if norm < 1e-12:
        raise InvalidInputError("rotation axis has zero length")
    x, y, z = a / norm
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def homogeneous(R: ArrayLike | None = None, p: ArrayLike | None = None) -> Array:
    """The 4×4 pose with rotation ``R`` (identity when absent) and translation ``p`` (zero when absent)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = np.asarray(R, dtype=np.float64)
    if p is not None:
        T[:3, 3] = _vector(p, 3, "translation")
    return T


def translation(p: ArrayLike) -> Array:
    """The pure translation by ``p``."""
    return homogeneous(p=p)


def pose_to_matrix(pos: ArrayLike, quat: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> Array:
    """The 4×4 pose of a position and a ``(w, x, y, z)`` quaternion."""
    return homogeneous(quat_to_matrix(quat), pos)


def matrix_to_pose(T: ArrayLike) -> tuple[Array, Array]:
    """``(pos, quat)`` of a 4×4 pose; the quaternion has ``w >= 0``."""
    M = as_pose_matrix(T)
    return M[:3, 3].copy(), matrix_to_quat(M[:3, :3])


def matrix_to_pose7(T: Array) -> Array:
    """``(x, y, z, qw, qx, qy, qz)`` of a 4×4 pose, without :func:`as_pose_matrix`'s checks: for matrices
    this code computed (the per-state hot paths of planning and validation)."""
    out = np.empty(7)
    out[:3] = T[:3, 3]
    out[3:] = matrix_to_quat(T[:3, :3])
    return out


def rigid_inverse(T: ArrayLike) -> Array:
    """Inverse of a rigid 4×4 pose: ``[Rᵀ, -Rᵀp]`` (exact for orthonormal R, no general inversion)."""
    M = np.asarray(T, dtype=np.float64)
    R, p = M[:3, :3], M[:3, 3]
    inv = np.eye(4)
    inv[:3, :3] = R.T
    inv[:3, 3] = -R.T @ p
    return inv


def compose(*poses: ArrayLike) -> Array:
    """The product ``poses[0] @ poses[1] @ …`` (the identity for no argument)."""
    out = np.eye(4)
    for T in poses:
        out = out @ np.asarray(T, dtype=np.float64)
    return out


def rotation_angle(R: ArrayLike) -> float:
    """Angle (rad, in [0, π]) of a rotation matrix; accurate near 0 (atan2 of the skew and trace parts)."""
    M = np.asarray(R, dtype=np.float64)
    skew = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    return math.atan2(0.5 * float(np.linalg.norm(skew)), 0.5 * (float(np.trace(M)) - 1.0))


def pose_error(T_a: ArrayLike, T_b: ArrayLike) -> tuple[float, float]:
    """``(position error in m, rotation error in rad)`` between two 4×4 poses."""
    A = np.asarray(T_a, dtype=np.float64)
    B = np.asarray(T_b, dtype=np.float64)
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3])), rotation_angle(A[:3, :3].T @ B[:3, :3])


def yaw_of_quat(quat: ArrayLike) -> float:
    """Yaw (rad, about the world z axis) of a ``(w, x, y, z)`` quaternion: the z-y-x Euler angle."""
    w, x, y, z = normalize_quat(quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_from_yaw(yaw: float) -> Array:
    """Quaternion ``(w, x, y, z)`` of a rotation by ``yaw`` (rad) about z."""
    return np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])


def wrap_angle(angle: ArrayLike) -> Array:
    """Angles wrapped into ``[-π, π)``."""
    a = np.asarray(angle, dtype=np.float64)
    return np.asarray((a + math.pi) % (2.0 * math.pi) - math.pi, dtype=np.float64)
