"""Algorithm 1: dropping steps, the drop, settling, and what g¹ says about it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from retamp.errors import InvalidInputError
from schemas import Bounds, Pose, RobotConfig, SceneConfig
from services.kinematics.frames import ee_world, object_world, pose_matrix
from services.kinematics.transforms import pose_to_matrix
from services.simulation import DropResult, Executor, choose_drop_steps, drop, drops
from services.simulation.replan_state import held_objects, new_configuration
from tests.services.simulation.conftest import Planned, held_scene, standing, synthetic


def _inside(scene: SceneConfig, result: DropResult) -> bool:
    return scene.workspace.contains(result.rest_pose.pos)


def test_drop_steps_are_distinct_holding_steps_and_seeded(one_arm_plan: Planned) -> None:
    traj = one_arm_plan.trajectory
    holding = set(traj.holding_steps().tolist())
    steps = choose_drop_steps(traj, 5, np.random.default_rng(3))
    assert len(steps) == len(set(steps)) == 5 and set(steps) <= holding and steps == sorted(steps)
    assert steps == choose_drop_steps(traj, 5, np.random.default_rng(3))
    assert choose_drop_steps(traj, 10_000, np.random.default_rng(3)) == sorted(holding)
    assert choose_drop_steps(traj, 0, np.random.default_rng(3)) == []


def test_a_dropped_box_comes_to_rest_on_the_floor_inside_the_walls(one_arm_plan: Planned) -> None:
    scene, traj = one_arm_plan.scene, one_arm_plan.trajectory
    holding = traj.holding_steps()
    step = int(holding[np.argmax(traj.objects[holding, 0, 2])])  # the highest point of the carry
    result = drop(scene, traj, step, np.random.default_rng(0))
    assert result.step == step and result.dropped_object == "b0" and result.holder == "r0"
    assert not result.timed_out and 0.0 < result.settle_time_s < 10.0
    assert result.warnings == [] and all(math.isfinite(v) for v in (*result.rest_pose.pos, *result.rest_pose.quat))
    assert _inside(scene, result)
    assert abs(result.rest_pose.pos[2] - 0.03) < 2e-3, "a 6 cm cube rests on the floor with its centre at 3 cm"
    assert result.feasible, result.reasons
    g1 = result.g1
    assert g1.robots[0].start == tuple(traj.q[step, 0])
    assert g1.objects[0].start == result.rest_pose and g1.objects[0].held_by is None
    assert g1.objects[0].goal == scene.objects[0].goal


def test_the_released_box_keeps_the_ee_velocity(one_arm_plan: Planned) -> None:
    scene, traj = one_arm_plan.scene, one_arm_plan.trajectory
    dt = scene.time_step_s
    holding = traj.holding_steps()
    speeds = np.linalg.norm(traj.ee[holding + 1, 0, :3] - traj.ee[holding - 1, 0, :3], axis=1) / (2 * dt)
    step = int(holding[np.argmax(speeds)])
    result = drop(scene, traj, step, np.random.default_rng(0))
    v = np.array(result.release_velocity[:3])
    assert np.linalg.norm(v) > 0.1
    v_ee = (traj.ee[step + 1, 0, :3] - traj.ee[step - 1, 0, :3]) / (2 * dt)
    assert np.linalg.norm(v - v_ee) < 0.1 * np.linalg.norm(v)


def test_two_robots_holding_one_drops_the_other_keeps_its_grasp(two_holding: SceneConfig) -> None:
    traj = standing(two_holding, 6)
    result = drop(two_holding, traj, 3, np.random.default_rng(1))
    dropped = result.dropped_object
    kept = "b1" if dropped == "b0" else "b0"
    holder = two_holding.object(kept).held_by
    g1 = result.g1
    assert g1.object(dropped).held_by is None and g1.object(dropped).start == result.rest_pose
    assert abs(result.rest_pose.pos[2] - 0.03) < 2e-3
    assert g1.object(kept).held_by == holder and g1.object(kept).grasp is not None
    robot = g1.robot(holder)
    T = object_world(ee_world(robot, robot.start_q), pose_matrix(g1.object(kept).grasp))
    assert np.abs(T - pose_matrix(g1.object(kept).start)).max() < 1e-6
    assert result.feasible, result.reasons
    others = {drop(two_holding, traj, 3, np.random.default_rng(s)).dropped_object for s in range(8)}
    assert others == {"b0", "b1"}, "the dropped object is drawn at random"


def test_reattaching_a_held_box_through_its_grasp_gives_its_mujoco_pose(husky_plan: Planned) -> None:
    """Eq. 3.1 as frames: object_world(ee_world(robot, q), grasp) is where MuJoCo has the held box."""
    scene, traj = husky_plan.scene, husky_plan.trajectory
    both = np.flatnonzero((traj.held >= 0).all(axis=1))
    step = int(both[len(both) // 2]) if both.size else int(traj.holding_steps()[0])
    ex = Executor(scene, traj)
    ex.run_to(step)
    poses = [Pose(pos=tuple(p), quat=tuple(q)) for p, q in (ex.object_pose(k) for k in range(len(scene.objects)))]
    held = held_objects(traj, step)
    dropped = sorted(held)[0]
    new = new_configuration(scene, traj, step, poses, {o: r for o, r in held.items() if o != dropped}, dropped)
    checked = 0
    for k, obj in enumerate(new.g1.objects):
        if obj.held_by is None:
            continue
        robot = new.g1.robot(obj.held_by)
        assert obj.grasp is not None and robot.start_q == tuple(traj.q[step, new.g1.robots.index(robot)])
        T = object_world(ee_world(robot, robot.start_q), pose_matrix(obj.grasp))
        pos, quat = ex.object_pose(k)
        assert np.abs(T - pose_to_matrix(pos, quat)).max() < 1e-6
        checked += 1
    assert checked == len(held) - 1
    if both.size:
        result = drop(scene, traj, step, np.random.default_rng(0))
        assert [o.held_by for o in result.g1.objects].count(None) == 1


def test_placed_boxes_are_done_and_untouched_ones_keep_their_start(husky_plan: Planned) -> None:
    scene, traj = husky_plan.scene, husky_plan.trajectory
    for k in range(len(scene.objects)):
        other = 1 - k
        picked_k = np.flatnonzero((traj.held == k).any(axis=1))
        picked_o = np.flatnonzero((traj.held == other).any(axis=1))
        before = [int(t) for t in picked_o if t < picked_k[0]]
        after = [int(t) for t in picked_o if t > picked_k[-1]]
        if before:  # k untouched while the other is held
            result = drop(scene, traj, before[len(before) // 2], np.random.default_rng(0))
            assert result.dropped_object == scene.objects[other].id
            if scene.objects[k].id not in result.disturbed:
                assert result.g1.objects[k].start == scene.objects[k].start
        if after:  # k placed, the other still held
            result = drop(scene, traj, after[len(after) // 2], np.random.default_rng(0))
            assert result.dropped_object == scene.objects[other].id
            assert result.g1.objects[k].start == scene.objects[k].goal, result.disturbed
            assert result.g1.objects[k].held_by is None


def test_g1_round_trips_as_json_and_is_deterministic(husky_plan: Planned) -> None:
    scene, traj = husky_plan.scene, husky_plan.trajectory
    steps = choose_drop_steps(traj, 3, np.random.default_rng(5))
    first = drops(scene, traj, steps, np.random.default_rng(11))
    again = [drop(scene, traj, s, rng) for rng in [np.random.default_rng(11)] for s in steps]
    for a, b in zip(first, again, strict=True):
        text = a.g1.model_dump_json()
        assert SceneConfig.model_validate_json(text) == a.g1
        assert text == b.g1.model_dump_json()
        assert (a.dropped_object, a.settle_time_s, a.reasons) == (b.dropped_object, b.settle_time_s, b.reasons)
        assert a.g1.family == scene.family and a.g1.seed == scene.seed
        assert a.g1.obstacles == scene.obstacles and a.g1.workspace == scene.workspace


def test_a_box_flung_out_of_reach_makes_g1_infeasible() -> None:
    """Wide walls, a fast swing of the shoulder: the box lands beyond the arm's reach."""
    wide = Bounds(lo=(-4.0, -4.0, 0.0), hi=(4.0, 4.0, 2.0))
    scene = held_scene([RobotConfig(id="r0", base=Pose(pos=(0.0, 0.0, 0.0)))], [(0.6, 0.0, 0.5)], wide)
    q = np.repeat(np.array(scene.robots[0].start_q)[None, None], 8, axis=0)
    q[:, 0, 0] += 0.4 * np.arange(8)  # 8 rad/s about the base
    traj = synthetic(scene, q, np.zeros((8, 1), dtype=np.int64))
    result = drop(scene, traj, 4, np.random.default_rng(0))
    assert not result.timed_out and result.warnings == []
    assert np.hypot(*result.rest_pose.pos[:2]) > 1.5
    assert not result.feasible
    assert any("'b0'" in r and "start" in r for r in result.reasons), result.reasons


def test_a_timeout_is_recorded(two_holding: SceneConfig) -> None:
    result = drop(two_holding, standing(two_holding, 4), 1, np.random.default_rng(0), timeout_s=0.05)
    assert result.timed_out and result.settle_time_s == 0.05
    assert not result.feasible and any("still moving" in r for r in result.reasons)


def test_no_drop_where_nothing_is_held(one_arm_plan: Planned) -> None:
    with pytest.raises(InvalidInputError, match="holds an object"):
        drop(one_arm_plan.scene, one_arm_plan.trajectory, 0, np.random.default_rng(0))


def test_a_box_dropped_during_a_handover_leaves_both_grippers(handover_plan: Planned) -> None:
    scene, traj = handover_plan.scene, handover_plan.trajectory
    both = np.flatnonzero((traj.held == 0).all(axis=1))
    if not both.size:
        pytest.skip("the planned handover has no step at which both robots hold the box")
    result = drop(scene, traj, int(both[0]), np.random.default_rng(0))
    assert result.g1.objects[0].held_by is None and not result.timed_out
    assert result.rest_pose.pos[2] < traj.objects[int(both[0]), 0, 2] - 0.05, "it fell"
