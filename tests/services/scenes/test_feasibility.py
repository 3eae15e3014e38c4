"""``check`` and ``reachable_robots`` on tiny hand-made scenes: each infeasibility is named precisely."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import pytest

from schemas import Bounds, ObjectConfig, Obstacle, Pose, RobotConfig, SceneConfig
from services.kinematics import ee_world, matrix_pose, object_in_ee, pose_matrix
from services.scenes.builder import build, initial_data
from services.scenes.feasibility import MAX_GRASP_WIDTH, check, grasp_poses, pick_and_place_robots, reachable_robots
from services.scenes.sampling import sample
from tests.conftest import one_arm_scene


def box(oid: str, pos: tuple[float, float, float], size: float = 0.06, **kw: object) -> ObjectConfig:
    goal = kw.pop("goal", Pose(pos=(0.0, 0.5, size / 2)))
    return ObjectConfig(id=oid, size=(size, size, size), start=Pose(pos=pos), goal=goal, **kw)  # type: ignore[arg-type]


def test_tiny_scene_is_feasible(tiny_scene: SceneConfig) -> None:
    report = check(tiny_scene)
    assert report.ok, report.reasons
    assert report.reasons == [] and len(report.checks) >= 5


def test_box_out_of_reach_names_object_pose_and_robots() -> None:
    scene = one_arm_scene(
        robots=[
            RobotConfig(id="r0", base=Pose(pos=(0.0, 0.0, 0.0))),
            RobotConfig(id="r1", base=Pose(pos=(0.0, -0.8, 0.0))),
        ],
        objects=[box("b1", (0.5, 0.0, 0.03), goal=Pose(pos=(0.9, 0.9, 0.03)))],
        workspace={"lo": (-1.0, -1.0, 0.0), "hi": (1.0, 1.0, 1.5)},
    )
    report = check(scene)
    assert not report.ok
    [reason] = report.reasons
    assert "'b1' goal (0.90, 0.90, 0.03)" in reason
    assert "no collision-free IK for any of r0, r1" in reason


def test_box_floating_in_the_air_is_not_resting() -> None:
    scene = one_arm_scene(objects=[box("b0", (0.5, 0.0, 0.25))])
    report = check(scene)
    assert not report.ok
    [reason] = [r for r in report.reasons if "resting" in r]
    assert "object 'b0' start (0.50, 0.00, 0.25)" in reason and "0.220 m above the floor" in reason


def test_interpenetrating_boxes_name_both() -> None:
    scene = one_arm_scene(
        objects=[
            box("b0", (0.5, 0.0, 0.03)),
            box("b1", (0.53, 0.02, 0.03), goal=Pose(pos=(0.0, -0.5, 0.03))),
        ]
    )
    report = check(scene)
    assert not report.ok
    [reason] = report.reasons
    assert "object 'b0' and object 'b1' interpenetrate" in reason and "at the start" in reason


def test_box_sunk_into_its_support() -> None:
    scene = one_arm_scene(objects=[box("b0", (0.5, 0.0, 0.025))])
    reasons = check(scene).reasons
    assert any("object 'b0' sinks 5.0 mm into its support the floor" in r for r in reasons)


def test_touching_boxes_are_fine() -> None:
    scene = one_arm_scene(
        objects=[box("b0", (0.5, 0.0, 0.03)), box("b1", (0.5, 0.06, 0.03), goal=Pose(pos=(0.0, -0.5, 0.03)))]
    )
    assert check(scene).ok, check(scene).reasons


def test_robot_touching_a_box_at_the_start() -> None:
    # at home the upper arm stands upright 0.138 m beside the base axis (mount -x): a box there hits it
    scene = one_arm_scene(objects=[box("b0", (-0.14, 0.0, 0.07), size=0.14, goal=Pose(pos=(0.5, 0.0, 0.07)))])
    report = check(scene)
    assert any(r.startswith("robot 'r0' collides with object 'b0' at the start") for r in report.reasons)


def test_goal_outside_the_workspace() -> None:
    scene = one_arm_scene(
        objects=[box("b0", (0.5, 0.0, 0.03), goal=Pose(pos=(0.7, 0.5, 0.03)))],
        workspace={"lo": (-0.6, -0.6, 0.0), "hi": (0.6, 0.6, 1.5)},
    )
    reasons = check(scene).reasons
    assert any("object 'b0' goal (0.70, 0.50, 0.03) lies outside the workspace" in r for r in reasons)


def test_all_ik_solutions_colliding_names_the_obstacle() -> None:
    # a lid 5 cm above the box: the tool cannot come down onto it
    lid = Obstacle(name="lid", size=(0.4, 0.4, 0.02), pose=Pose(pos=(0.5, 0.0, 0.12)), support=False)
    scene = one_arm_scene(obstacles=[lid])
    [reason] = check(scene).reasons
    assert "object 'b0' start (0.50, 0.00, 0.03): no collision-free IK for any of r0" in reason
    assert "obstacle 'lid'" in reason


def test_box_on_a_table_rests_and_a_box_beside_it_does_not() -> None:
    table = Obstacle(name="table", kind="table", size=(0.4, 0.4, 0.2), pose=Pose(pos=(0.55, 0.0, 0.1)))
    on = one_arm_scene(obstacles=[table], objects=[box("b0", (0.55, 0.1, 0.23))])
    assert check(on).ok, check(on).reasons
    off = one_arm_scene(obstacles=[table], objects=[box("b0", (0.55, 0.3, 0.23), goal=Pose(pos=(0.0, 0.5, 0.03)))])
    assert any("'b0' start (0.55, 0.30, 0.23): not resting" in r for r in check(off).reasons)


def test_tilted_box_rests_on_its_lowest_corner() -> None:
    # rotated 45° about x: it stands on an edge, its lowest corners on the floor
    a = math.radians(45.0)
    quat = (math.cos(a / 2), math.sin(a / 2), 0.0, 0.0)
    half_diag = 0.03 * math.sqrt(2.0)
    resting = one_arm_scene(
        objects=[
            ObjectConfig(
                id="b0",
                size=(0.06, 0.06, 0.06),
                start=Pose(pos=(0.5, 0.0, half_diag), quat=quat),
                goal=Pose(pos=(0.0, 0.5, 0.03)),
            )
        ]
    )
    assert not [r for r in check(resting).reasons if "resting" in r]
    lifted = one_arm_scene(
        objects=[
            ObjectConfig(
                id="b0",
                size=(0.06, 0.06, 0.06),
                start=Pose(pos=(0.5, 0.0, half_diag + 0.05), quat=quat),
                goal=Pose(pos=(0.0, 0.5, 0.03)),
            )
        ]
    )
    assert any("'b0' start" in r and "not resting" in r for r in check(lifted).reasons)


def test_box_lying_on_its_side_is_reachable_through_its_upward_face() -> None:
    quat = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # its y axis now points down
    scene = one_arm_scene(
        objects=[
            ObjectConfig(
                id="b0",
                size=(0.06, 0.10, 0.04),
                start=Pose(pos=(0.5, 0.0, 0.05), quat=quat),
                goal=Pose(pos=(0.0, 0.5, 0.02)),
            )
        ]
    )
    assert check(scene).ok, check(scene).reasons


def _held_at_home(robot: RobotConfig) -> ObjectConfig:
    """A box held by ``robot`` at home: it hangs below the cup, its top face on the EE origin."""
    T_ee = ee_world(robot, robot.home)
    T_obj = T_ee.copy()
    T_obj[:3, 3] += T_ee[:3, 2] * 0.03
    return ObjectConfig(
        id="b0",
        size=(0.06, 0.06, 0.06),
        start=matrix_pose(T_obj),
        goal=Pose(pos=(0.5, 0.0, 0.03)),
        held_by=robot.id,
        grasp=matrix_pose(object_in_ee(T_ee, T_obj)),
    )


def test_held_box_consistent_with_its_grasp_is_fine_and_inconsistent_is_named() -> None:
    robot = RobotConfig(id="r0", base=Pose(pos=(0.0, 0.0, 0.0)))
    held = _held_at_home(robot)
    x, y, z = held.start.pos
    scene = one_arm_scene(robots=[robot], objects=[held])
    assert check(scene).ok, check(scene).reasons
    off = held.model_copy(update={"start": Pose(pos=(x + 0.02, y, z), quat=held.start.quat)})
    reasons = check(one_arm_scene(robots=[robot], objects=[off])).reasons
    assert any("object 'b0'" in r and "held by 'r0'" in r and "20.0 mm" in r for r in reasons)


def test_held_box_may_start_beyond_the_walls_but_a_free_box_may_not() -> None:
    robot = RobotConfig(id="r0", base=Pose(pos=(0.0, 0.0, 0.0)))
    held = _held_at_home(robot)
    top = held.start.pos[2] - 0.1  # the ceiling wall lies below the held box
    workspace = Bounds(lo=(-1.0, -1.0, 0.0), hi=(1.0, 1.0, top))
    scene = one_arm_scene(robots=[robot], objects=[held], workspace=workspace)
    assert check(scene).ok, check(scene).reasons
    free = held.model_copy(update={"held_by": None, "grasp": None})
    reasons = check(one_arm_scene(robots=[robot], objects=[free], workspace=workspace)).reasons
    assert any("'b0' start" in r and "outside the workspace" in r for r in reasons)


def test_reachable_robots_lists_only_those_in_reach_in_scene_order() -> None:
    scene = one_arm_scene(
        robots=[
            RobotConfig(id="near", base=Pose(pos=(0.0, 0.0, 0.0))),
            RobotConfig(id="far", base=Pose(pos=(-0.6, 0.9, 0.0))),
            RobotConfig(id="also", base=Pose(pos=(0.9, -0.5, 0.0))),
        ],
        objects=[box("b0", (0.5, 0.0, 0.03))],
    )
    assert reachable_robots(scene, "b0", "start") == ["near", "also"]
    assert reachable_robots(scene, "b0", "goal") == ["near", "far"]


def test_vacuum_grasps_touch_the_top_face_pointing_down() -> None:
    yaw = 0.3
    pose = Pose(pos=(0.5, 0.1, 0.04), quat=(math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))
    grasps = grasp_poses((0.06, 0.08, 0.08), pose, "vacuum")
    assert len(grasps) == 4
    for T in grasps:
        np.testing.assert_allclose(T[:3, 3], (0.5, 0.1, 0.08), atol=1e-12)
        np.testing.assert_allclose(T[:3, 2], (0.0, 0.0, -1.0), atol=1e-12)
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        assert np.linalg.det(T[:3, :3]) > 0.99
    yaws = sorted(round(math.atan2(T[1, 0], T[0, 0]) - yaw, 6) % round(2 * math.pi, 6) for T in grasps)
    np.testing.assert_allclose(yaws, [0.0, math.pi / 2, math.pi, 3 * math.pi / 2], atol=1e-5)


def test_gripper_grasps_close_across_a_side_that_fits_the_stroke() -> None:
    pose = Pose(pos=(0.5, 0.0, 0.05))
    grasps = grasp_poses((0.05, 0.11, 0.10), pose, "gripper")
    assert len(grasps) == 2  # across x (50 mm) only; the 110 mm side does not fit
    for T in grasps:
        assert abs(abs(T[0, 0]) - 1.0) < 1e-12  # the closing axis (EE x) along the box's x
        assert T[2, 3] == pytest.approx(0.10 - 0.025)  # 25 mm below the top face
    assert grasp_poses((0.09, 0.11, 0.1), pose, "gripper") == []
    assert MAX_GRASP_WIDTH < 0.085


def test_gripper_fingers_close_across_the_box_in_mujoco() -> None:
    """The grasp frame agrees with the builder: at the IK solution the pads stand on either side."""
    robot = RobotConfig(id="r0", base=Pose(pos=(0.0, 0.0, 0.0)), end_effector="gripper")
    scene = one_arm_scene(robots=[robot], objects=[box("b0", (0.5, 0.1, 0.03), size=0.06)])
    from services.kinematics import ik_ee_world

    T = grasp_poses((0.06, 0.06, 0.06), scene.objects[0].start, "gripper")[0]
    q = ik_ee_world(robot, T)[0]
    model = build(scene.model_copy(update={"robots": [robot.model_copy(update={"start": tuple(q)})]}), visual=False)
    data = initial_data(model)
    pads = [data.geom(f"r0/gripper/{side}_pad1").xpos for side in ("left", "right")]
    centre = np.asarray(scene.objects[0].start.pos)
    across = [float(np.dot(p - centre, T[:3, 0])) for p in pads]
    assert sorted(np.sign(across)) == [-1.0, 1.0] and min(abs(a) for a in across) > 0.03


def test_check_uses_exact_collision_state() -> None:
    """The contacts the check reads (kinematics + collision) are those of a full mj_forward."""
    scene = sample("conveyor", 1)
    model = build(scene, visual=False)
    data = initial_data(model, scene)
    ncon = data.ncon
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    assert data.ncon == ncon


def test_four_arm_check_is_fast() -> None:
    scene = sample("conveyor", 2, objects=4)
    check(scene)  # warm caches (asset parse, numba)
    start = time.perf_counter()
    report = check(scene)
    elapsed = time.perf_counter() - start
    assert report.ok
    assert elapsed < 0.3, f"check of a 4-arm scene took {elapsed:.3f} s"


def test_check_accepts_a_prebuilt_model(tiny_scene: SceneConfig) -> None:
    model = build(tiny_scene, visual=False)
    assert check(tiny_scene, model).ok
    assert pose_matrix(tiny_scene.objects[0].start).shape == (4, 4)


def test_pick_and_place_robots_are_those_that_take_the_box_and_also_set_it_down() -> None:
    scene = one_arm_scene(
        robots=[
            RobotConfig(id="r0", base=Pose(pos=(0.0, 0.0, 0.0))),
            RobotConfig(id="r1", base=Pose(pos=(1.0, 0.0, 0.0), quat=(0.0, 0.0, 0.0, 1.0))),
        ],
        objects=[
            box("near", (0.5, 0.0, 0.03), goal=Pose(pos=(-0.5, 0.0, 0.03))),
            box("both", (0.5, 0.3, 0.03), goal=Pose(pos=(0.5, -0.3, 0.03))),
        ],
        workspace={"lo": (-1.0, -1.0, 0.0), "hi": (2.0, 1.0, 1.5)},
    )
    assert set(reachable_robots(scene, "near", "start")) == {"r0", "r1"}
    found = pick_and_place_robots(scene)
    assert found["near"] == ["r0"]  # r1 takes it but cannot reach its goal
    assert found["both"] == ["r0", "r1"]


def test_sampled_shelf_boxes_each_have_a_robot_that_picks_and_places_them() -> None:
    scene = sample("shelf", 1003, robots=2, objects=3)
    assert all(pick_and_place_robots(scene).values())
