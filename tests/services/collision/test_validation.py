"""The sphere model never misses a MuJoCo penetration: random full states, 0 false negatives."""

from __future__ import annotations

import pytest

from schemas import SceneConfig
from services.collision.validation import validate
from tests.services.collision.scenes import arm_and_box, facing_arms, four_arms

STATES = 20_000


def _check(scene: SceneConfig, n: int, near_home: float = 0.5) -> None:
    report = validate(scene, n, seed=7, near_home=near_home)
    assert report.states == n
    assert report.false_negatives == 0, report
    assert report.mujoco_colliding > 0 and report.ours_colliding >= report.mujoco_colliding - report.false_negatives
    assert report.mujoco_colliding < n  # some free states, so false alarms are measured


@pytest.mark.parametrize(
    "scene",
    [arm_and_box("vacuum"), facing_arms("vacuum"), arm_and_box("gripper"), facing_arms("gripper")],
    ids=["arm-box-vacuum", "facing-vacuum", "arm-box-gripper", "facing-gripper"],
)
def test_no_false_negatives(scene: SceneConfig) -> None:
    _check(scene, STATES)


def test_uniform_states_too() -> None:
    _check(facing_arms("vacuum"), STATES, near_home=0.0)


@pytest.mark.slow
def test_family_scene_100k() -> None:
    try:
        from services.scenes.sampling import sample

        scene = sample("conveyor", 3)
    except ImportError:  # pragma: no cover - sampling is another module's
        scene = four_arms()
    _check(scene, 100_000)


@pytest.mark.slow
def test_four_arms_by_hand() -> None:
    _check(four_arms("gripper"), 30_000)
