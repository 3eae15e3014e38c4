"""The state of every object at a grid step, derived from the tracks: resting at start, carried, or placed."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from schemas import SceneConfig
from schemas.trajectory import NOT_HELD
from services.kinematics.frames import ee_world, pose_matrix
from services.kinematics.transforms import matrix_to_pose
from services.planning.tracks import PlanState

Array = NDArray[np.float64]


class ObjectTimeline:
    """Object poses over time for a plan state (4×4 world matrices)."""

    def __init__(self, scene: SceneConfig, state: PlanState) -> None:
        self.scene = scene
        self.state = state
        self.starts = [pose_matrix(o.start) for o in scene.objects]
        self.goals = [pose_matrix(o.goal) for o in scene.objects]
        self.robots = list(scene.robots)

    def resting(self, k: int, t: int) -> Array | None:
        """The pose of object ``k`` at step ``t`` when no robot holds it, else ``None``."""
        ev = self.state.events
        if k in ev.placed and t >= ev.placed[k]:
            return self.goals[k]
        if k in ev.picked and t >= ev.picked[k]:
            return None
        return self.starts[k]

    def pose(self, k: int, t: int, q_t: Array, held_t: NDArray[np.int64]) -> Array:
        """The pose of object ``k`` at step ``t`` given all robots' joints ``q_t`` (R, 6) and holdings."""
        holders = np.flatnonzero(held_t == k)
        if holders.size:
            r = int(holders[0])
            return ee_world(self.robots[r], q_t[r]) @ self.state.grasp(r, k)
        rest = self.resting(k, t)
        return rest if rest is not None else self.starts[k]

    def poses7(self, steps: int, q: Array, held: NDArray[np.int64]) -> Array:
        """(steps, O, 7) object poses (x, y, z, qw, qx, qy, qz) along a joint grid."""
        out = np.empty((steps, len(self.scene.objects), 7))
        for t in range(steps):
            for k in range(len(self.scene.objects)):
                pos, quat = matrix_to_pose(self.pose(k, t, q[t], held[t]))
                out[t, k, :3], out[t, k, 3:] = pos, quat
        return out


def ee_poses7(scene: SceneConfig, q: Array) -> Array:
    """(T, R, 7) end-effector world poses along a joint grid (T, R, 6)."""
    T, R = q.shape[:2]
    out = np.empty((T, R, 7))
    for r, robot in enumerate(scene.robots):
        for t in range(T):
            pos, quat = matrix_to_pose(ee_world(robot, q[t, r]))
            out[t, r, :3], out[t, r, 3:] = pos, quat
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
