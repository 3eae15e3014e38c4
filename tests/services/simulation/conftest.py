"""Real plans (planned once per session) and hand-made trajectories for the simulation tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from schemas import Bounds, ObjectConfig, Pose, RobotConfig, SceneConfig, Sequence, Task
from schemas.plan import Plan
from schemas.trajectory import NOT_HELD, Trajectory
from services.kinematics.frames import ee_world, ik_ee_world, matrix_pose, pose_matrix
from services.kinematics.ur5e import nearest
from services.planning.registry import get_planner
from services.planning.task_plan import TaskPlanner
from services.planning.world_state import ee_poses7
from services.scenes.sampling import sample
from tests.conftest import one_arm_scene


@dataclass(frozen=True)
class Planned:
    scene: SceneConfig
    plan: Plan
    trajectory: Trajectory


def _plan(scene: SceneConfig, tasks: tuple[Task, ...]) -> Planned:
    setup = get_planner("strrt", scene, seed=0)
    planner = TaskPlanner(scene, setup.motion, setup.checker)
    outcome = planner.plan(Sequence(tasks=tasks))
    assert outcome.valid and planner.last is not None, outcome.reason
    return Planned(scene, planner.last.plan, planner.last.trajectory)


@pytest.fixture(scope="session")
def one_arm_plan() -> Planned:
    return _plan(one_arm_scene(), (Task(type="pick", robots=("r0",), object="b0"),))


@pytest.fixture(scope="session")
def husky_plan() -> Planned:
    """Husky, 2 robots × 2 boxes, each robot picks one box: their holding times overlap."""
    scene = sample("husky", 0, robots=2, objects=2)
    r0, r1 = (r.id for r in scene.robots)
    b0, b1 = (o.id for o in scene.objects)
    for first, second in ((r0, r1), (r1, r0)):
        try:
            return _plan(
                scene,
                (Task(type="pick", robots=(first,), object=b0), Task(type="pick", robots=(second,), object=b1)),
            )
        except AssertionError:
            continue
    pytest.skip("the planner found no plan for the husky seed-0 scene with either assignment")


DOWN = np.diag([1.0, -1.0, -1.0])
"""EE orientation pointing straight down (its z along world −z)."""


def hold_config(robot: RobotConfig, at: tuple[float, float, float]) -> np.ndarray:
    """Joints that put the robot's EE at ``at``, pointing down, nearest its home."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = DOWN, at
    q = nearest(ik_ee_world(robot, T), np.array(robot.home))
    assert q is not None, f"no IK for {robot.id} at {at}"
    return q


def held_scene(
    robots: list[RobotConfig], holds: list[tuple[float, float, float]], workspace: Bounds, size: float = 0.06
) -> SceneConfig:
    """Each robot starts at a pose holding a cube of side ``size`` under its EE (a vacuum grasp of the top face)."""
    grasp = Pose(pos=(0.0, 0.0, size / 2))
    placed_robots, objects = [], []
    for i, (robot, at) in enumerate(zip(robots, holds, strict=True)):
        q = hold_config(robot, at)
        placed = robot.model_copy(update={"start": tuple(float(v) for v in q)})
        start = matrix_pose(ee_world(placed, q) @ pose_matrix(grasp))
        goal = Pose(pos=(at[0], at[1] + (0.3 if at[1] >= 0 else -0.3), size / 2))
        objects.append(
            ObjectConfig(id=f"b{i}", size=(size,) * 3, start=start, goal=goal, held_by=robot.id, grasp=grasp)
        )
        placed_robots.append(placed)
    return SceneConfig(family="random", seed=7, robots=placed_robots, objects=objects, workspace=workspace)


def synthetic(scene: SceneConfig, q: np.ndarray, held: np.ndarray) -> Trajectory:
    """A trajectory from joints (T, R, 6) and holdings (T, R); a held object rides on its initial grasp."""
    grasps = {o.id: pose_matrix(o.grasp) for o in scene.objects if o.grasp is not None}
    objects = np.empty((q.shape[0], len(scene.objects), 7))
    for t in range(q.shape[0]):
        for k, obj in enumerate(scene.objects):
            T = pose_matrix(obj.start)
            for r, robot in enumerate(scene.robots):
                if held[t, r] == k:
                    T = ee_world(robot, q[t, r]) @ grasps[obj.id]
            p = matrix_pose(T)
            objects[t, k] = (*p.pos, *p.quat)
    return Trajectory(
        robot_ids=tuple(r.id for r in scene.robots),
        object_ids=tuple(o.id for o in scene.objects),
        q=q,
        ee=ee_poses7(scene, q),
        objects=objects,
        held=held.astype(np.int64),
    )


def standing(scene: SceneConfig, steps: int) -> Trajectory:
    """Every robot stands at its start for ``steps`` steps holding what it holds at the start."""
    q = np.repeat(np.array([r.start_q for r in scene.robots])[None], steps, axis=0)
    held = np.full((steps, len(scene.robots)), NOT_HELD)
    for k, obj in enumerate(scene.objects):
        if obj.held_by is not None:
            held[:, [r.id for r in scene.robots].index(obj.held_by)] = k
    return synthetic(scene, q, held)


@pytest.fixture
def two_holding() -> SceneConfig:
    """Two arms on the floor, each holding a cube 0.3 m above the floor."""
    robots = [
        RobotConfig(id="r0", base=Pose(pos=(0.0, 0.5, 0.0))),
        RobotConfig(id="r1", base=Pose(pos=(0.0, -0.5, 0.0))),
    ]
    return held_scene(robots, [(0.5, 0.4, 0.3), (0.5, -0.4, 0.3)], Bounds(lo=(-1.0, -1.5, 0.0), hi=(1.2, 1.5, 1.5)))


@pytest.fixture(scope="session")
def handover_plan() -> Planned:
    """Random family, seed 0, 2 robots × 1 box, handed over from r1 to r0."""
    scene = sample("random", 0, robots=2, objects=1)
    try:
        return _plan(scene, (Task(type="handover", robots=("r1", "r0"), object="b0"),))
    except AssertionError as exc:
        pytest.skip(f"the planner found no handover for the random seed-0 scene: {exc}")
