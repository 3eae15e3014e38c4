"""The new initial configuration g¹ after a drop (DESIGN.md "Drops"; thesis §3.1.2, eq. 3.1).

- robots start at their joint angles at the dropping step;
- an object placed before the step (held earlier, not held now) is done: it starts at its goal;
- an object not yet picked keeps its start;
- the dropped object starts where it came to rest (possibly tilted);
- an object still held is ``held_by`` its holder with ``grasp`` = its pose in the holder's EE frame,
  ``T_ee_obj = T_world_ee⁻¹ · T_world_obj`` (eq. 3.1 as a frame transform, :func:`object_in_ee`), and
  starts at its world pose;
- family, seed, obstacles, workspace, time step and floor are the original scene's.

A placed or untouched object that the drop knocked away (more than :data:`DISTURBED_TOL` from its goal or
start) starts where it came to rest instead, and is reported as disturbed: g¹ is the resting state.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from typing import Literal

import numpy as np

from schemas import ObjectConfig, Pose, RobotConfig, SceneConfig
from schemas.trajectory import NOT_HELD, Trajectory
from services.kinematics import pose_error
from services.kinematics.frames import ee_world, matrix_pose, object_in_ee, pose_matrix

ObjectState = Literal["untouched", "held", "placed"]

DISTURBED_TOL = (5e-3, math.radians(3.0))
"""Position (m) and rotation (rad) beyond which a resting object no longer counts as at its start or goal."""


@dataclass(frozen=True)
class NewConfiguration:
    g1: SceneConfig
    disturbed: list[str]
    """Ids of placed or untouched objects the drop moved away from their goal or start."""


def object_states(trajectory: Trajectory, step: int) -> list[ObjectState]:
    """Per object at ``step``: ``held`` by some robot, ``placed`` (held before, not now) or ``untouched``."""
    out: list[ObjectState] = []
    for k in range(len(trajectory.object_ids)):
        if (trajectory.held[step] == k).any():
            out.append("held")
        elif (trajectory.held[:step] == k).any():
            out.append("placed")
        else:
            out.append("untouched")
    return out


def new_configuration(
    scene: SceneConfig,
    trajectory: Trajectory,
    step: int,
    rest_poses: Seq[Pose],
    holders: Mapping[str, str],
    dropped: str,
) -> NewConfiguration:
    """g¹ from the simulated state after the drop.

    ``rest_poses``: every object's world pose at rest, in scene order; ``holders``: object id → id of the
    robot still holding it; ``dropped``: the id of the released object.
    """
    q = trajectory.q[step]
    robots = [r.model_copy(update={"start": tuple(float(v) for v in q[i])}) for i, r in enumerate(scene.robots)]
    by_id: dict[str, RobotConfig] = {r.id: r for r in robots}
    states = object_states(trajectory, step)
    objects: list[ObjectConfig] = []
    disturbed: list[str] = []
    for obj, pose, state in zip(scene.objects, rest_poses, states, strict=True):
        holder = holders.get(obj.id)
        if holder is not None:
            robot = by_id[holder]
            grasp = matrix_pose(object_in_ee(ee_world(robot, robot.start_q), pose_matrix(pose)))
            objects.append(obj.model_copy(update={"start": pose, "held_by": holder, "grasp": grasp}))
            continue
        start = pose
        if obj.id != dropped:
            nominal = obj.goal if state == "placed" else obj.start
            if _near(nominal, pose, obj.size):
                start = nominal
            else:
                disturbed.append(obj.id)
        objects.append(obj.model_copy(update={"start": start, "held_by": None, "grasp": None}))
    g1 = SceneConfig.model_validate(
        scene.model_dump()
        | {
            "robots": [r.model_dump() for r in robots],
            "objects": [o.model_dump() for o in objects],
        }
    )
    return NewConfiguration(g1=g1, disturbed=disturbed)


def held_objects(trajectory: Trajectory, step: int) -> dict[str, str]:
    """Object id → robot id for every object held at ``step``."""
    return {
        trajectory.object_ids[int(k)]: trajectory.robot_ids[r]
        for r, k in enumerate(trajectory.held[step])
        if k != NOT_HELD
    }


def _near(nominal: Pose, pose: Pose, size: tuple[float, float, float]) -> bool:
    """Whether a box of ``size`` at ``pose`` lies at ``nominal``, up to the box's symmetries (a box placed
    half a turn about its vertical is at its goal)."""
    T_nominal, T = pose_matrix(nominal), pose_matrix(pose)
    for S in _symmetries(size):
        T_sym = T_nominal.copy()
        T_sym[:3, :3] = T_nominal[:3, :3] @ S
        dp, dr = pose_error(T_sym, T)
        if dp <= DISTURBED_TOL[0] and dr <= DISTURBED_TOL[1]:
            return True
    return False


def _symmetries(size: tuple[float, float, float]) -> list[np.ndarray]:
    """The rotations (signed permutation matrices, det +1) that map a box of ``size`` onto itself."""
    out = []
    extents = np.asarray(size)
    for perm in itertools.permutations(range(3)):
        if not np.allclose(extents[list(perm)], extents, rtol=0.0, atol=1e-9):
            continue
        for signs in itertools.product((1.0, -1.0), repeat=3):
            S = np.zeros((3, 3))
            S[range(3), perm] = signs
            if np.linalg.det(S) > 0:
                out.append(S)
    return out
