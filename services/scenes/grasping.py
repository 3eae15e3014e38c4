"""Grasp configurations with their approach: what a robot needs to take (or set down) a box at a pose.

One criterion for both the scene sampler's reachability check and the task planner's pick: an IK solution
at the grasp pose that is collision-free (the tool may touch the grasped box), and on the same IK branch
an approach configuration backed off from it that is collision-free too. A sampled scene whose boxes pass
it has, for every start and goal, a grasp the planner can descend to.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from schemas import Pose, RobotConfig
from services.kinematics import ik_ee_world, pose_matrix, rigid_inverse
from services.kinematics.transforms import rot_z
from services.kinematics.ur5e import nearest

Array = NDArray[np.float64]
StateTest = Callable[[Array], bool]

APPROACHES = (0.10, 0.06, 0.03)
"""Distances (m) of the pre-grasp and pre-place poses from the grasp and place poses along the EE axis,
the largest collision-free one first."""
SLIDE_OUT = 0.10
SLIDE_LIFT = 0.015
"""The sliding approach: this far (m) towards the robot, this far (m) up."""
MAX_APPROACH_JOINT_MOVE = 0.8
"""An approach configuration more than this (rad, any joint) from its grasp one is on another IK branch."""
PLACE_CLEARANCE = 0.003
"""A box is set down this far (m) above its goal and released; it settles onto its support."""


@dataclass(frozen=True)
class Candidate:
    """A grasp or place configuration with its approach configuration above it."""

    q_above: Array
    q_at: Array
    T_ee: Array


def approach_offsets(robot: RobotConfig, T_ee: Array) -> list[Array]:
    """Where the approach pose may lie relative to a grasp or place pose, in order of preference: backed off
    along the tool axis (:data:`APPROACHES`), else slid out towards the robot's base just above the support
    (the way out of a shelf)."""
    out = [-T_ee[:3, 2] * back for back in APPROACHES]
    towards = np.asarray(robot.base.pos, dtype=np.float64) - T_ee[:3, 3]
    towards[2] = 0.0
    norm = float(np.linalg.norm(towards))
    if norm > 1e-6:
        out.append(towards / norm * SLIDE_OUT + np.array([0.0, 0.0, SLIDE_LIFT]))
    return out


def grasp_candidates(robot: RobotConfig, T_ee: Array, free_at: StateTest, free_above: StateTest) -> list[Candidate]:
    """The IK solutions at ``T_ee`` that ``free_at`` accepts, each with the first approach configuration of
    :func:`approach_offsets` on the same IK branch that ``free_above`` accepts (solutions without one are
    left out)."""
    out: list[Candidate] = []
    for q_at in ik_ee_world(robot, T_ee):
        if not free_at(q_at):
            continue
        for offset in approach_offsets(robot, T_ee):
            T_above = T_ee.copy()
            T_above[:3, 3] += offset
            q_above = nearest(ik_ee_world(robot, T_above), q_at)
            if q_above is None or float(np.max(np.abs(q_above - q_at))) > MAX_APPROACH_JOINT_MOVE:
                continue
            if free_above(q_above):
                out.append(Candidate(q_above=q_above, q_at=q_at, T_ee=T_ee))
                break
    return out


def grasp_in_ee(cand: Candidate, start: Pose) -> Array:
    """The pose of a box in the EE frame when it is grasped at its ``start`` with ``cand``."""
    return rigid_inverse(cand.T_ee) @ pose_matrix(start)


def place_frames(goal: Pose) -> list[Array]:
    """Where a box is released: its goal raised by :data:`PLACE_CLEARANCE`, and the same turned half a turn
    about its vertical axis (a box so turned occupies the same space)."""
    T = pose_matrix(goal)
    T[2, 3] += PLACE_CLEARANCE
    turned = T.copy()
    turned[:3, :3] = T[:3, :3] @ rot_z(np.pi)
    return [T, turned]


def place_candidates(
    robot: RobotConfig, goal: Pose, rel: Array, free_at: StateTest, free_above: StateTest
) -> list[Candidate]:
    """Configurations that set a box held at ``rel`` (its pose in the EE frame) down at ``goal``
    (:func:`place_frames`), each with its approach, as :func:`grasp_candidates` finds them."""
    out: list[Candidate] = []
    for T_obj in place_frames(goal):
        out.extend(grasp_candidates(robot, T_obj @ rigid_inverse(rel), free_at, free_above))
    return out
