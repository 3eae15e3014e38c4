"""TAPAS / 24-data-gen import: held objects, supports, and the three record layouts."""

from __future__ import annotations

import numpy as np
import pytest

from retamp.errors import InvalidInputError
from services.kinematics.frames import ee_world, object_world, pose_matrix
from services.scenes.tapas import import_tapas

ROBOT = {"base_pos": [0, 0, 0.0], "base_quat": [1, 0, 0, 0], "type": "ur5_vacuum"}
BOX = {"shape": [0.05, 0.05, 0.05], "start_pos": [0.5, 0, 0.425], "start_quat": [1, 0, 0, 0],
       "goal_pos": [0.4, 0.3, 0.425], "goal_quat": [1, 0, 0, 0]}


@pytest.mark.parametrize("layout", ["list", "mapping", "wrapped"])
def test_record_layouts(layout: str) -> None:
    named = [dict(ROBOT, name="a0")]
    robots = {"list": named, "mapping": {"a0": ROBOT}, "wrapped": {"robots": named}}
    scene = import_tapas(robots[layout], [BOX])
    assert scene.robots[0].id == "a0"


def test_raised_boxes_get_a_table_and_the_workspace_covers_the_reach() -> None:
    scene = import_tapas({"a0": ROBOT}, [BOX])
    (table,) = scene.obstacles
    assert table.kind == "table"
    assert table.pose.pos[2] + table.size[2] / 2 == pytest.approx(0.4)
    assert scene.workspace.contains((0.5, 0.0, 0.5))


def test_an_object_parented_to_a_robot_tool_starts_held_with_its_relative_pose() -> None:
    held = dict(BOX, parent="a0_ur_vacuum")
    scene = import_tapas({"a0": ROBOT}, [held])
    obj = scene.objects[0]
    assert obj.held_by == "a0" and obj.grasp is not None
    T_world = object_world(ee_world(scene.robots[0], np.asarray(scene.robots[0].start_q)), pose_matrix(obj.grasp))
    assert np.allclose(T_world, pose_matrix(obj.start), atol=1e-9)


def test_missing_and_malformed_fields_are_named() -> None:
    with pytest.raises(InvalidInputError, match="robot 'a0': missing field 'base_pos'"):
        import_tapas({"a0": {"type": "ur5_vacuum"}}, [BOX])
    with pytest.raises(InvalidInputError, match="field 'shape' has 2 numbers; expected 3"):
        import_tapas({"a0": ROBOT}, [dict(BOX, shape=[0.1, 0.1])])
    with pytest.raises(InvalidInputError, match="unknown family"):
        import_tapas({"a0": ROBOT}, [BOX], family="kitchen")
