"""End-effector frames of a placed UR5e and the held-object transform (thesis eq. 3.1) as frame algebra.

Frames: ``world`` → ``mount`` (``RobotConfig.base``; the Menagerie model is attached there) → ``flange``
(the model's ``attachment_site``, :func:`services.kinematics.ur5e.fk`) → ``ee``. The EE frame is the
flange frame moved along its own +z axis by the tool's length (:data:`TOOL_OFFSET`), same orientation;
the scene builder puts the site ``{robot_id}/ee`` exactly there.

Relation to eq. 3.1 of the thesis: there the held object's pose is composed from the wrist-mesh frame
``C01`` of the last link, a fixed rotation ``C12 = R̂x·Rx·Ry`` that turns the mesh axes into tool axes, and
the tool offset ``r12 = [Δr, 0, 0]`` along the mesh's x axis, then the grasp pose of the object in that
tool frame. Here the EE frame is defined directly from the flange site, whose z axis already points out
of the tool: that fixed rotation is the identity and the offset is ``[0, 0, Δr]`` along the site's z.
What remains of eq. 3.1 is the plain composition ``T_world_obj = T_world_ee · T_ee_obj``
(:func:`object_world`) and its inverse ``T_ee_obj = T_world_ee⁻¹ · T_world_obj`` (:func:`object_in_ee`),
which is constant while the object is held.
"""

from __future__ import annotations

from functools import cache, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from retamp.errors import UnknownNameError
from schemas import Pose, RobotConfig
from services.kinematics.transforms import (
    as_pose_matrix,
    matrix_to_pose,
    pose_to_matrix,
    rigid_inverse,
    translation,
)
from services.kinematics.ur5e import fk, fk_batch, ik_solutions

Array = NDArray[np.float64]

TOOL_OFFSET: dict[str, float] = {"vacuum": 0.104, "gripper": 0.169}
"""Flange-to-EE distance (m) along the flange z axis, per end effector (thesis §3.1.2)."""


def tool_offset(end_effector: str) -> float:
    """The tool length (m) of ``end_effector``; an unknown name is refused."""
    try:
        return TOOL_OFFSET[end_effector]
    except KeyError:
        raise UnknownNameError("end effector", end_effector, TOOL_OFFSET) from None


def ee_in_flange(end_effector: str) -> Array:
    """The fixed 4×4 pose of the EE frame in the flange frame: a translation along the flange z."""
    return _ee_in_flange(end_effector).copy()


@cache
def _ee_in_flange(end_effector: str) -> Array:
    return translation((0.0, 0.0, tool_offset(end_effector)))


def pose_matrix(pose: Pose) -> Array:
    """The 4×4 matrix of a schema :class:`~schemas.Pose`."""
    return pose_to_matrix(pose.pos, pose.quat)


def matrix_pose(T: ArrayLike) -> Pose:
    """The schema :class:`~schemas.Pose` of a 4×4 matrix."""
    pos, quat = matrix_to_pose(T)
    w, x, y, z = (float(v) for v in quat)
    return Pose(pos=(float(pos[0]), float(pos[1]), float(pos[2])), quat=(w, x, y, z))


def mount_matrix(robot: RobotConfig) -> Array:
    """World pose of the robot's mount frame (``robot.base``)."""
    return _pose_matrix(robot.base.pos, robot.base.quat).copy()


@lru_cache(maxsize=4096)
def _pose_matrix(pos: tuple[float, float, float], quat: tuple[float, float, float, float]) -> Array:
    """The matrix of a pose, cached: mounts are few and every EE pose and IK query needs one."""
    return pose_to_matrix(pos, quat)


def ee_in_mount(q: ArrayLike, end_effector: str) -> Array:
    """Mount-frame pose of the EE frame at joint vector ``q``."""
    return fk(q) @ _ee_in_flange(end_effector)


def ee_world(robot: RobotConfig, q: ArrayLike) -> Array:
    """World pose of the robot's EE frame at joint vector ``q``."""
    return _pose_matrix(robot.base.pos, robot.base.quat) @ ee_in_mount(q, robot.end_effector)


def ee_world_batch(robot: RobotConfig, qs: ArrayLike) -> Array:
    """``(n, 4, 4)`` world poses of the robot's EE frame per row of ``qs`` ``(n, 6)`` (one compiled FK)."""
    q = np.ascontiguousarray(qs, dtype=np.float64).reshape(-1, 6)
    return _pose_matrix(robot.base.pos, robot.base.quat) @ fk_batch(q) @ _ee_in_flange(robot.end_effector)


def ik_ee_world(robot: RobotConfig, T_world_ee: ArrayLike) -> Array:
    """All IK solutions ``(k, 6)`` that put the robot's EE frame at world pose ``T_world_ee``.

    Same conventions as :func:`services.kinematics.ur5e.ik`; an unreachable pose gives ``(0, 6)``.
    """
    T = as_pose_matrix(T_world_ee, "EE target")
    T_mount_flange = _mount_inverse(robot.base.pos, robot.base.quat) @ T @ _flange_in_ee(robot.end_effector)
    return ik_solutions(T_mount_flange)


@lru_cache(maxsize=4096)
def _mount_inverse(pos: tuple[float, float, float], quat: tuple[float, float, float, float]) -> Array:
    return rigid_inverse(_pose_matrix(pos, quat))


@cache
def _flange_in_ee(end_effector: str) -> Array:
    return rigid_inverse(_ee_in_flange(end_effector))


def object_in_ee(T_world_ee: ArrayLike, T_world_obj: ArrayLike) -> Array:
    """The grasp: the object's pose in the EE frame, ``T_ee_obj = T_world_ee⁻¹ · T_world_obj``."""
    return rigid_inverse(as_pose_matrix(T_world_ee, "EE pose")) @ as_pose_matrix(T_world_obj, "object pose")


def object_world(T_world_ee: ArrayLike, T_ee_obj: ArrayLike) -> Array:
    """The held object's world pose, ``T_world_obj = T_world_ee · T_ee_obj`` (eq. 3.1)."""
    return as_pose_matrix(T_world_ee, "EE pose") @ as_pose_matrix(T_ee_obj, "grasp")
