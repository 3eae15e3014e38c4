"""The state of every object at a grid step, derived from the tracks: resting at start, carried, or placed."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from schemas import SceneConfig
from schemas.trajectory import NOT_HELD
from services.kinematics.frames import ee_world, ee_world_batch, pose_matrix
from services.kinematics.transforms import matrix_to_pose7
from services.planning.tracks import PlanState

Array = NDArray[np.float64]


class ObjectTimeline:
    """Object poses over time for a plan state."""

    def __init__(self, scene: SceneConfig, state: PlanState, rest: RestPoses | None = None) -> None:
        self.scene = scene
        self.state = state
        self.robots = list(scene.robots)
        self._starts7, self._goals7 = rest if rest is not None else rest_poses(scene)

    def pose7(self, k: int, t: int, q_t: Array, holder: int) -> Array:
        """The pose (x, y, z, qw, qx, qy, qz) of object ``k`` at step ``t``, given all robots' joints ``q_t``
        (R, 6) and the robot that holds it (-1: none; it rests at its goal once placed, else at its start).
        Resting poses come from a cache (read-only arrays)."""
        if holder >= 0:
            return matrix_to_pose7(ee_world(self.robots[holder], q_t[holder]) @ self.state.grasp(holder, k))
        return self.rest_pose7(k, t)

    def rest_pose7(self, k: int, t: int) -> Array:
        """The pose of object ``k`` at step ``t`` when no robot holds it: at its goal once placed, else at its
        start (a read-only array from the cache)."""
        ev = self.state.events
        if k in ev.placed and t >= ev.placed[k]:
            return self._goals7[k]
        return self._starts7[k]

    def poses7(self, steps: int, q: Array, held: NDArray[np.int64]) -> Array:
        """(steps, O, 7) object poses (x, y, z, qw, qx, qy, qz) along a joint grid."""
        out = np.empty((steps, len(self.scene.objects), 7))
        for t in range(steps):
            holders = holders_of(held[t], len(self.scene.objects))
            for k in range(len(self.scene.objects)):
                out[t, k] = self.pose7(k, t, q[t], holders[k])
        return out


RestPoses = tuple[list[Array], list[Array]]


def rest_poses(scene: SceneConfig) -> RestPoses:
    """Each object's start and goal pose (x, y, z, qw, qx, qy, qz), as read-only arrays."""
    return [_pose7(pose_matrix(o.start)) for o in scene.objects], [_pose7(pose_matrix(o.goal)) for o in scene.objects]


def holders_of(held: NDArray[np.int64], n_objects: int) -> list[int]:
    """Per object, the first robot whose entry of ``held`` is that object (-1: none)."""
    out = [-1] * n_objects
    for r, k in enumerate(held.tolist()):
        if k >= 0 and out[k] < 0:
            out[k] = r
    return out


def _pose7(T: Array) -> Array:
    out = matrix_to_pose7(T)
    out.flags.writeable = False
    return out


def ee_poses7(scene: SceneConfig, q: Array) -> Array:
    """(T, R, 7) end-effector world poses along a joint grid (T, R, 6)."""
    T, R = q.shape[:2]
    out = np.empty((T, R, 7))
    for r, robot in enumerate(scene.robots):
        for t, E in enumerate(ee_world_batch(robot, q[:, r])):
            out[t, r] = matrix_to_pose7(E)
    return out


def initial_holdings(scene: SceneConfig) -> tuple[list[int], tuple[tuple[int, int, Array], ...]]:
    """Which object each robot holds at the start, and the grasps of those objects."""
    ids = [r.id for r in scene.robots]
    held = [NOT_HELD] * len(ids)
    grasps = []
    for k, obj in enumerate(scene.objects):
        if obj.held_by is not None and obj.grasp is not None:
            r = ids.index(obj.held_by)
            held[r] = k
            grasps.append((r, k, pose_matrix(obj.grasp)))
    return held, tuple(grasps)
