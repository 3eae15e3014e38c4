"""Planning a pick sequence end to end with the OMPL baseline, validated against MuJoCo."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from schemas import Pose, Sequence, Task
from services.planning.ompl_baseline import plan_ompl
from services.planning.task_plan import TaskPlanner
from services.planning.validation import validate
from tests.conftest import one_arm_scene

PICK = Sequence(tasks=(Task(type="pick", robots=("r0",), object="b0"),))


@pytest.fixture(scope="module")
def planned():  # type: ignore[no-untyped-def]
    scene = one_arm_scene()
    planner = TaskPlanner(scene, plan_ompl)
    outcome = planner.plan(PICK)
    assert planner.last is not None
    return scene, outcome, planner.last


def test_one_arm_one_box_plans_and_validates(planned) -> None:  # type: ignore[no-untyped-def]
    scene, outcome, last = planned
    assert outcome.valid, outcome.reason
    assert last.report.ok and last.report.states_checked > last.trajectory.steps
    traj = last.trajectory
    assert outcome.makespan == traj.makespan > 0
    assert np.allclose(traj.q[-1, 0], scene.robots[0].home)
    assert np.linalg.norm(traj.objects[-1, 0, :3] - np.array(scene.objects[0].goal.pos)) < 1e-6
    assert traj.holding_steps().size > 0
    labels = [a.label for a in last.plan.robots[0].actions]
    assert labels == ["approach", "descend", "grasp", "lift", "carry", "place", "release", "retreat", "home"]


def test_validation_rejects_a_too_fast_step_and_a_misplaced_object(planned) -> None:  # type: ignore[no-untyped-def]
    scene, _, last = planned
    traj = last.trajectory
    q = traj.q.copy()
    q[10:, 0, 0] += 0.3
    fast = dataclasses.replace(traj, q=q)
    report = validate(scene, fast)
    assert not report.ok and any("limit 0.05 rad per step" in r for r in report.reasons)
    objects = traj.objects.copy()
    objects[-1, 0, 0] += 0.2
    report = validate(scene, dataclasses.replace(traj, objects=objects))
    assert not report.ok and any("from its goal" in r for r in report.reasons)


def test_validation_rejects_an_arm_through_the_floor(planned) -> None:  # type: ignore[no-untyped-def]
    scene, _, last = planned
    traj = last.trajectory
    q = traj.q.copy()
    q[:, 0, 1] = 0.8  # shoulder lifted down into the floor
    report = validate(scene, dataclasses.replace(traj, q=q))
    assert not report.ok and any("floor" in r for r in report.reasons)


def test_unreachable_goal_fails_with_a_clear_reason() -> None:
    scene = one_arm_scene()
    far = scene.objects[0].model_copy(update={"goal": Pose(pos=(3.0, 0.0, 0.03))})
    scene = scene.model_copy(update={"objects": [far]})
    outcome = TaskPlanner(scene, plan_ompl).plan(PICK)
    assert not outcome.valid
    assert "robot 'r0' has no grasp of 'b0' with which it can also place it" in (outcome.reason or "")


def test_handover_between_two_arms_plans_and_validates() -> None:
    from schemas import RobotConfig
    from services.kinematics.transforms import quat_from_yaw

    base = one_arm_scene()
    partner = RobotConfig(id="r1", base=Pose(pos=(1.0, 0.0, 0.0), quat=tuple(quat_from_yaw(np.pi))))
    box = base.objects[0].model_copy(
        update={"size": (0.08, 0.08, 0.08), "start": Pose(pos=(0.45, 0.0, 0.04)), "goal": Pose(pos=(0.9, 0.5, 0.04))}
    )
    scene = base.model_copy(update={"robots": [base.robots[0], partner], "objects": [box]})
    planner = TaskPlanner(scene, plan_ompl)
    outcome = planner.plan(Sequence(tasks=(Task(type="handover", robots=("r0", "r1"), object="b0"),)))
    assert outcome.valid, outcome.reason
    assert planner.last is not None
    held = planner.last.trajectory.held
    took = int(np.flatnonzero(held[:, 1] == 0)[0])
    assert held[took, 0] == 0, "the first robot still holds the box when the second takes it"
    assert (held[took + 2 :, 0] == -1).all()
    assert not planner.plan(PICK).valid  # the goal is out of the first robot's reach


def test_two_arms_side_by_side_hand_over_in_front_of_them() -> None:
    """On the Husky the arms stand side by side: the box cannot change hands between their shoulders."""
    from services.planning.registry import get_planner
    from services.scenes.sampling import sample

    scene = sample("husky", 1001, robots=2, objects=2)
    setup = get_planner("strrt", scene, 0)
    planner = TaskPlanner(scene, setup.motion, setup.checker)
    handover = Task(type="handover", robots=("r0", "r1"), object="b0")
    outcome = planner.plan(Sequence(tasks=(handover, Task(type="pick", robots=("r0",), object="b1"))))
    assert outcome.valid, outcome.reason
    assert planner.last is not None
    shoulders_x = max(r.base.pos[0] for r in scene.robots)
    held = planner.last.trajectory.held
    took = int(np.flatnonzero(held[:, 1] == 0)[0])
    assert planner.last.trajectory.objects[took, 0, 0] > shoulders_x + 0.1


def _crossing_scene():  # type: ignore[no-untyped-def]
    """Two arms facing each other whose boxes swap sides: their straight paths cross."""
    from schemas import ObjectConfig, RobotConfig
    from services.kinematics.transforms import quat_from_yaw

    base = one_arm_scene()
    r1 = RobotConfig(id="r1", base=Pose(pos=(1.1, 0.0, 0.0), quat=tuple(quat_from_yaw(np.pi))))
    b0 = ObjectConfig(id="b0", size=(0.06, 0.06, 0.06), start=Pose(pos=(0.45, 0.25, 0.03)),
                      goal=Pose(pos=(0.65, -0.25, 0.03)))
    b1 = ObjectConfig(id="b1", size=(0.06, 0.06, 0.06), start=Pose(pos=(0.65, 0.25, 0.03)),
                      goal=Pose(pos=(0.45, -0.25, 0.03)))
    return base.model_copy(update={"robots": [base.robots[0], r1], "objects": [b0, b1]})


def test_two_arms_whose_paths_cross_are_separated_in_time_and_validate() -> None:
    from services.planning.registry import get_planner

    scene = _crossing_scene()
    seq = Sequence(
        tasks=(Task(type="pick", robots=("r0",), object="b0"), Task(type="pick", robots=("r1",), object="b1"))
    )
    setup = get_planner("strrt", scene, seed=3)
    planner = TaskPlanner(scene, setup.motion, setup.checker)
    outcome = planner.plan(seq)
    assert outcome.valid, outcome.reason
    assert planner.last is not None
    q = planner.last.trajectory.q
    moving = np.abs(np.diff(q, axis=0)).max(axis=2) > 1e-9  # (T-1, R)
    assert (~moving[:, 1]).any(), "the second arm never waits"
    # same seed, same plan
    again = get_planner("strrt", scene, seed=3)
    twin = TaskPlanner(scene, again.motion, again.checker)
    assert twin.plan(seq) == outcome
    assert twin.last is not None and np.array_equal(twin.last.trajectory.q, q)


@pytest.mark.parametrize(("family", "robots", "objects", "seed"), [("husky", 2, 2, 1001), ("conveyor", 4, 3, 1008)])
def test_every_box_of_a_sampled_scene_has_a_task_the_planner_accepts(
    family: str, robots: int, objects: int, seed: int
) -> None:
    from services.planning.registry import get_planner
    from services.scenes.sampling import sample

    scene = sample(family, seed, robots=robots, objects=objects)
    setup = get_planner("strrt", scene, 0)
    planner = TaskPlanner(scene, setup.motion, setup.checker)
    space = planner.sequence_space()
    assert all(any(t.type == "pick" for t in space.options[o.id]) for o in scene.objects)


def test_validation_skips_only_pairs_it_ignores_and_restores_the_model(planned, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from services.planning import validation
    from services.scenes.builder import build

    scene, _, last = planned
    traj = last.trajectory
    q = traj.q.copy()
    q[40:, 0, 1] += 0.6  # into the floor and through the box on the way
    bad = dataclasses.replace(traj, q=q)
    model = build(scene, visual=False)
    before = model.geom_contype.copy(), model.geom_conaffinity.copy()
    skipped = validate(scene, bad, model=model)
    assert np.array_equal(model.geom_contype, before[0]) and np.array_equal(model.geom_conaffinity, before[1])
    monkeypatch.setattr(validation, "_skip_still_pairs", lambda model, idx: None)
    every_pair = validate(scene, bad, model=model)
    assert not skipped.ok and skipped.reasons == every_pair.reasons
    assert skipped.states_checked == every_pair.states_checked
