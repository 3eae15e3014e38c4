"""g¹ from hand-made resting states: object states, done boxes up to their symmetry, disturbed boxes."""

from __future__ import annotations

import math

import numpy as np

from schemas import Pose
from services.scenes.feasibility import check
from services.simulation.replan_state import new_configuration, object_states
from tests.services.simulation.conftest import Planned


def _yaw(pose: Pose, angle: float) -> Pose:
    w, x, y, z = pose.quat
    c, s = math.cos(angle / 2), math.sin(angle / 2)
    return Pose(pos=pose.pos, quat=(c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w))


def test_object_states_follow_the_holdings(husky_plan: Planned) -> None:
    traj = husky_plan.trajectory
    first = int(traj.holding_steps()[0])
    assert object_states(traj, 0) == ["untouched"] * len(traj.object_ids)
    assert "held" in object_states(traj, first)
    assert object_states(traj, traj.steps - 1) == ["placed"] * len(traj.object_ids)


def test_placed_half_a_turn_round_is_done_and_a_knocked_box_is_disturbed(one_arm_plan: Planned) -> None:
    scene, traj = one_arm_plan.scene, one_arm_plan.trajectory
    end = traj.steps - 1
    goal = scene.objects[0].goal
    turned = _yaw(Pose(pos=(goal.pos[0] + 1e-3, goal.pos[1], goal.pos[2]), quat=goal.quat), math.pi)
    new = new_configuration(scene, traj, end, [turned], {}, dropped="")
    assert new.g1.objects[0].start == goal and new.disturbed == []
    knocked = Pose(pos=(goal.pos[0] + 0.05, goal.pos[1], goal.pos[2]))
    new = new_configuration(scene, traj, end, [knocked], {}, dropped="")
    assert new.g1.objects[0].start == knocked and new.disturbed == ["b0"]


def test_a_hand_made_g1_with_the_box_out_of_reach_is_infeasible(one_arm_plan: Planned) -> None:
    scene, traj = one_arm_plan.scene, one_arm_plan.trajectory
    step = int(traj.holding_steps()[len(traj.holding_steps()) // 2])
    far = Pose(pos=(0.95, 0.95, 0.03), quat=(math.cos(0.3), 0.0, 0.0, math.sin(0.3)))
    new = new_configuration(scene, traj, step, [far], {}, dropped="b0")
    assert new.g1.objects[0].start == far
    assert np.allclose(new.g1.robots[0].start_q, traj.q[step, 0])
    report = check(new.g1)
    assert not report.ok and any(r.startswith("object 'b0' start") for r in report.reasons), report.reasons
