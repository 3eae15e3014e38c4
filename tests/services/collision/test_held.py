"""A box held at the EE: penetrations of the box are collisions, its own tool is not."""

from __future__ import annotations

import numpy as np
import pytest

from schemas import ObjectConfig, Pose, SceneConfig
from services.collision import kernels as kn
from services.collision.validation import validate
from services.collision.world import build_world, set_held
from services.kinematics.frames import ik_ee_world
from services.kinematics.transforms import homogeneous, rot_x
from tests.services.collision.scenes import arm_and_box, facing_arms

SIZE = (0.08, 0.06, 0.12)


def holding(scene: SceneConfig, robot: str = "r0") -> SceneConfig:
    """``scene`` with its object held under ``robot``'s EE (box top face on the suction cup)."""
    obj = scene.objects[0]
    held = ObjectConfig(
        id=obj.id, size=SIZE, start=obj.start, goal=obj.goal, held_by=robot, grasp=Pose(pos=(0.0, 0.0, SIZE[2] / 2))
    )
    return scene.model_copy(update={"objects": [held]})


def down_at(scene: SceneConfig, robot: str, xyz: tuple[float, float, float]) -> np.ndarray:
    """Joints that put ``robot``'s EE at ``xyz`` pointing straight down (elbow up, the first valid one)."""
    sols = ik_ee_world(scene.robot(robot), homogeneous(rot_x(np.pi), xyz))
    assert len(sols), xyz
    return np.ascontiguousarray(sols[0])


def _free_arm(world, r: int, q: np.ndarray) -> bool:  # type: ignore[no-untyped-def]
    on = bool(world.held_on[r])
    world.held_on[r] = False
    free = not kn.robot_vs_static(world, r, q)
    world.held_on[r] = on
    return free


def test_held_box_hits_the_floor_and_the_obstacle() -> None:
    scene = holding(arm_and_box("vacuum"))
    world, _ = build_world(scene)
    assert world.held_on[0]
    for z, expect in ((SIZE[2] + 0.01, False), (SIZE[2] - 0.01, True)):
        q = None
        for sol in ik_ee_world(scene.robot("r0"), homogeneous(rot_x(np.pi), (0.3, -0.35, z))):
            if _free_arm(world, 0, np.ascontiguousarray(sol)):
                q = np.ascontiguousarray(sol)
                break
        assert q is not None
        assert kn.held_vs_static(world, 0, q) is expect
        assert kn.robot_vs_static(world, 0, q) is expect
        box = kn.held_box_world(world, 0, q)
        assert box[2, 3] == pytest.approx(z - SIZE[2] / 2)
    # the obstacle: the table top is at 0.3 m around (0.55, 0)
    q = down_at(scene, "r0", (0.5, 0.0, 0.3 + SIZE[2] - 0.02))
    assert kn.held_vs_static(world, 0, q)
    set_held(world, 0, None)
    assert not kn.held_vs_static(world, 0, q)


def test_held_box_never_collides_with_its_own_tool() -> None:
    scene = holding(arm_and_box("gripper"))
    world, _ = build_world(scene)
    q = down_at(scene, "r0", (0.3, -0.35, 0.5))
    assert not kn.robot_vs_static(world, 0, q)  # the box overlaps the open fingers: ignored


def test_held_box_against_another_robot() -> None:
    scene = holding(facing_arms("vacuum"), robot="a")
    world, _ = build_world(scene)
    qa = down_at(scene, "a", (0.45, 0.0, 0.6))
    bottom = 0.6 - SIZE[2]
    # robot b's suction cup points up from below the box: 3 cm under it, then 2 cm into it
    up = [
        np.ascontiguousarray(s)
        for z in (bottom - 0.03, bottom + 0.02)
        for s in ik_ee_world(scene.robot("b"), homogeneous(np.eye(3), (0.45, 0.0, z)))[:1]
    ]
    assert len(up) == 2
    qb_clear, qb_into = up
    assert not kn.robot_vs_robot(world, 0, qa, 1, qb_clear)
    assert kn.robot_vs_robot(world, 0, qa, 1, qb_into)
    set_held(world, 0, None)
    assert not kn.robot_vs_robot(world, 0, qa, 1, qb_into)


def test_held_box_validated_against_mujoco() -> None:
    report = validate(holding(facing_arms("vacuum"), robot="a"), 20_000, seed=3, near_home=0.5)
    assert report.false_negatives == 0, report


def test_ignored_and_timed_boxes() -> None:
    from services.collision.world import set_box_interval, set_ignored

    scene = arm_and_box("vacuum")
    world, info = build_world(scene)
    b = info.boxes.index("obstacle/table")
    q = down_at(scene, "r0", (0.5, 0.0, 0.3 - 0.02))  # the suction cup (EE point) 2 cm into the table
    assert kn.robot_vs_static(world, 0, q)
    set_ignored(world, 0, b)
    assert not kn.robot_vs_static(world, 0, q)
    set_ignored(world, 0, b, False)
    set_box_interval(world, b, 5.0, 8.0)
    assert not kn.robot_vs_static(world, 0, q, 2.0) and kn.robot_vs_static(world, 0, q, 6.0)
    goal = info.object_goal["b0"]
    assert not world.box_on[goal] and world.box_on[info.object_start["b0"]]


def test_support_boxes_are_ignored_only_by_the_base_links() -> None:
    world, info = build_world(facing_arms("vacuum"))
    floor, ped = info.boxes.index("floor"), info.boxes.index("obstacle/ped")
    assert world.box_min_link[0, floor] == 2 and world.box_min_link[0, ped] == 0  # a on the floor
    assert world.box_min_link[1, ped] == 2 and world.box_min_link[1, floor] == 0  # b mounted on the pedestal


def test_finger_cover_follows_the_grasp_state() -> None:
    """A 1 cm cube at the pinch point is between the open fingers (free, also in MuJoCo); the fingers of a
    robot that holds a box may be closed on it, so then it collides."""
    from schemas import Obstacle
    from services.collision.validation import MujocoChecker
    from services.scenes.builder import build

    base = arm_and_box("gripper")
    at = (0.3, -0.35, 0.5)
    scene = base.model_copy(
        update={"obstacles": [*base.obstacles, Obstacle(name="probe", size=(0.01, 0.01, 0.01), pose=Pose(pos=at))]}
    )
    model = build(scene, visual=False)
    world, _ = build_world(scene, model)
    q = down_at(scene, "r0", at)
    assert not kn.robot_vs_static(world, 0, q)
    assert MujocoChecker(scene, model).deepest(q[None]) >= 0.0
    set_held(world, 0, homogeneous(np.eye(3), (0.0, 0.0, 0.2)), np.full(3, 0.0005))  # a grain 20 cm beyond
    assert kn.robot_vs_static(world, 0, q)
    set_held(world, 0, None)
    assert not kn.robot_vs_static(world, 0, q)
