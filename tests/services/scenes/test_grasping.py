"""``grasp_candidates``: grasp and approach configurations on one IK branch, filtered by the given tests."""

from __future__ import annotations

import numpy as np

from schemas import SceneConfig
from services.kinematics import ee_world
from services.scenes.feasibility import grasp_poses
from services.scenes.grasping import APPROACHES, MAX_APPROACH_JOINT_MOVE, approach_offsets, grasp_candidates


def _grasp(scene: SceneConfig) -> np.ndarray:
    obj, robot = scene.objects[0], scene.robots[0]
    return grasp_poses(obj.size, obj.start, robot.end_effector)[0]


def test_candidates_grasp_at_the_pose_and_approach_backed_off_on_the_same_branch(tiny_scene: SceneConfig) -> None:
    robot, T = tiny_scene.robots[0], _grasp(tiny_scene)
    cands = grasp_candidates(robot, T, lambda q: True, lambda q: True)
    assert cands
    for c in cands:
        np.testing.assert_allclose(ee_world(robot, c.q_at), T, atol=1e-6)
        assert float(np.max(np.abs(c.q_above - c.q_at))) <= MAX_APPROACH_JOINT_MOVE
        above = ee_world(robot, c.q_above)
        np.testing.assert_allclose(above[:3, 3], T[:3, 3] - T[:3, 2] * APPROACHES[0], atol=1e-6)


def test_blocked_approaches_fall_back_in_order_and_none_free_gives_no_candidate(tiny_scene: SceneConfig) -> None:
    robot, T = tiny_scene.robots[0], _grasp(tiny_scene)
    first = approach_offsets(robot, T)[0]

    def only_later(q: np.ndarray) -> bool:
        return not np.allclose(ee_world(robot, q)[:3, 3], T[:3, 3] + first, atol=1e-6)

    later = grasp_candidates(robot, T, lambda q: True, only_later)
    assert later
    for c in later:
        np.testing.assert_allclose(ee_world(robot, c.q_above)[:3, 3], T[:3, 3] - T[:3, 2] * APPROACHES[1], atol=1e-6)
    assert grasp_candidates(robot, T, lambda q: True, lambda q: False) == []
    assert grasp_candidates(robot, T, lambda q: False, lambda q: True) == []
