"""Playback of a planned trajectory in MuJoCo: arms exact, held boxes welded, placed boxes at their goals."""

from __future__ import annotations

import numpy as np

from schemas import Bounds
from services.kinematics.frames import ee_world
from services.kinematics.transforms import pose_to_matrix, quat_to_matrix
from services.simulation import Executor
from tests.services.simulation.conftest import Planned, standing


def test_playback_follows_the_plan(one_arm_plan: Planned) -> None:
    scene, traj = one_arm_plan.scene, one_arm_plan.trajectory
    ex = Executor(scene, traj)
    worst = 0.0
    for t in range(1, traj.steps):
        ex.run_to(t)
        assert np.array_equal(ex.data.qpos[ex.index.arm_qpos], traj.q[t])
        assert np.abs(ex.ee_site_pose(0) - ee_world(scene.robots[0], traj.q[t, 0])).max() < 1e-9
        if traj.held[t, 0] == 0:
            pos, _ = ex.object_pose(0)
            worst = max(worst, float(np.linalg.norm(pos - traj.objects[t, 0, :3])))
    assert worst < 1e-3, f"a held box strays {worst * 1e3:.2f} mm from its planned pose"
    pos, _ = ex.object_pose(0)
    assert np.linalg.norm(pos - np.array(scene.objects[0].goal.pos)) < 2e-3
    assert ex.warnings() == [] and ex.finite()


def test_weld_holds_the_relative_pose_it_was_switched_on_with(one_arm_plan: Planned) -> None:
    scene, traj = one_arm_plan.scene, one_arm_plan.trajectory
    t_grasp = int(traj.holding_steps()[0])
    ex = Executor(scene, traj)
    ex.run_to(t_grasp)
    e = int(ex.index.weld[0, 0])
    assert ex.data.eq_active[e] == 1 and ex.holding[0] == 0
    rel = pose_to_matrix(ex.model.eq_data[e, 3:6], ex.model.eq_data[e, 6:10])
    tool = ex.index.tool[0]
    T_tool = pose_to_matrix(ex.data.xpos[tool], ex.data.xquat[tool])
    ex.run_to(t_grasp + 10)
    T_obj = pose_to_matrix(*ex.object_pose(0))
    T_tool = pose_to_matrix(ex.data.xpos[tool], ex.data.xquat[tool])
    assert np.abs(np.linalg.inv(T_tool) @ T_obj - rel).max() < 2e-4


def test_angular_velocity_is_given_in_the_world_frame(one_arm_plan: Planned) -> None:
    """MuJoCo's free joint wants it in the body frame: the executor converts."""
    scene, traj = one_arm_plan.scene, one_arm_plan.trajectory
    ex = Executor(scene, traj)
    ex.model.opt.gravity[:] = 0.0
    body = ex.index.obj_body[0]
    ex.model.body_inertia[body] = ex.model.body_inertia[body].mean()  # torque-free spin at constant ω
    ex.data.qpos[ex.index.obj_qpos[0] : ex.index.obj_qpos[0] + 7] = (0.3, 0.3, 0.8, 0.9, 0.3, 0.2, 0.1)
    ex.data.qpos[ex.index.obj_qpos[0] + 3 : ex.index.obj_qpos[0] + 7] /= np.linalg.norm((0.9, 0.3, 0.2, 0.1))
    R0 = quat_to_matrix(ex.object_pose(0)[1])
    w = np.array([0.3, -0.2, 1.0])
    ex.set_object_velocity(0, np.zeros(3), w)
    ex.hold_still(50)
    angle, axis = np.linalg.norm(w) * 50 * ex.model.opt.timestep, w / np.linalg.norm(w)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    turn = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    assert np.abs(quat_to_matrix(ex.object_pose(0)[1]) - turn @ R0).max() < 1e-9


def test_a_held_box_passes_the_walls_and_a_released_one_is_caught_inside(one_arm_plan: Planned) -> None:
    """The planner carries boxes over the workspace's bounds; the walls only keep released boxes in."""
    low = one_arm_plan.scene.model_copy(update={"workspace": Bounds(lo=(-1.0, -1.0, 0.0), hi=(1.0, 1.0, 0.09))})
    traj = one_arm_plan.trajectory
    above = [int(t) for t in traj.holding_steps() if traj.objects[t, 0, 2] - 0.03 > 0.09]
    assert above, "the plan never lifts the box above 9 cm"
    ex = Executor(low, traj)
    ex.run_to(above[0])
    assert ex.walls_off[0]
    pos, _ = ex.object_pose(0)
    assert np.linalg.norm(pos - traj.objects[above[0], 0, :3]) < 1e-3
    ex.release(0)
    assert ex.walls_off[0], "released above the ceiling: the walls must not catch it half-way"
    ex.settle(1e-3, 1e-2, 0.2, 3.0)
    assert not ex.walls_off[0]
    assert abs(ex.object_pose(0)[0][2] - 0.03) < 2e-3


def test_fork_is_independent(two_holding) -> None:  # type: ignore[no-untyped-def]
    ex = Executor(two_holding, standing(two_holding, 4))
    copy = ex.fork()
    copy.release(0)
    copy.hold_still(100)
    assert ex.holding.tolist() == [0, 1] and ex.data.eq_active.sum() == 2
    assert ex.object_pose(0)[0][2] > copy.object_pose(0)[0][2] + 0.05
