"""SceneConfig and its parts: refusals name the field and the allowed range; JSON round trips exactly."""

from __future__ import annotations

import contextlib
import json
import math
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from schemas import SceneConfig
from tests.conftest import one_arm_scene


def _raw() -> dict[str, Any]:
    return json.loads(one_arm_scene().model_dump_json())


def _refused(raw: dict[str, Any]) -> str:
    with pytest.raises(ValidationError) as info:
        SceneConfig.model_validate(raw)
    return str(info.value)


def test_round_trip_is_exact() -> None:
    scene = one_arm_scene()
    text = scene.model_dump_json()
    again = SceneConfig.model_validate_json(text)
    assert again == scene
    assert again.model_dump_json() == text


def test_unnormalised_quaternion_is_normalised() -> None:
    raw = _raw()
    raw["robots"][0]["base"]["quat"] = [2.0, 0.0, 0.0, 0.0]
    assert SceneConfig.model_validate(raw).robots[0].base.quat == (1.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    ("path", "value", "expected"),
    [
        (("objects", 0, "size"), [-1.0, 0.0, 0.0], "allowed range is [0.01, 0.5]"),
        (("objects", 0, "size"), [0.6, 0.1, 0.1], "allowed range is [0.01, 0.5]"),
        (("objects", 0, "start", "pos"), [math.nan, 0.0, 0.0], "finite"),
        (("robots", 0, "base", "pos"), [math.inf, 0.0, 0.0], "finite"),
        (("objects", 0, "goal", "quat"), [0.0, 0.0, 0.0, 0.0], "zero length"),
        (("robots", 0, "base", "quat"), [math.nan, 0.0, 0.0, 1.0], "finite"),
        (("family",), "kitchen", "'random', 'husky', 'conveyor' or 'shelf'"),
        (("robots", 0, "end_effector"), "magnet", "'vacuum' or 'gripper'"),
        (("robots", 0, "vmax"), [0.05, 0.05, 0.05, 0.05, 0.05, -1.0], "(0, 1] rad per step"),
        (("time_step_s",), 0.0, "greater than 0"),
    ],
)
def test_invalid_values_are_refused_with_field_and_range(path: tuple[Any, ...], value: Any, expected: str) -> None:
    raw = _raw()
    node = raw
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    message = _refused(raw)
    assert expected in message
    assert str(path[-1]) in message


def test_duplicate_ids_are_refused() -> None:
    raw = _raw()
    raw["objects"].append(dict(raw["objects"][0]))
    assert "duplicate id 'b0' in objects" in _refused(raw)
    raw = _raw()
    raw["robots"].append(dict(raw["robots"][0]))
    assert "duplicate id 'r0' in robots" in _refused(raw)


def test_too_many_robots_or_objects_are_refused() -> None:
    raw = _raw()
    robot = raw["robots"][0]
    raw["robots"] = [dict(robot, id=f"r{i}") for i in range(7)]
    assert "at most 6" in _refused(raw)
    raw = _raw()
    box = raw["objects"][0]
    raw["objects"] = [dict(box, id=f"b{i}") for i in range(9)]
    assert "at most 8" in _refused(raw)


def test_held_by_must_name_a_robot_and_come_with_a_grasp() -> None:
    raw = _raw()
    raw["objects"][0]["held_by"] = "r9"
    raw["objects"][0]["grasp"] = {"pos": [0, 0, 0.03], "quat": [1, 0, 0, 0]}
    assert "held_by 'r9' is not a robot" in _refused(raw)
    raw = _raw()
    raw["objects"][0]["held_by"] = "r0"
    assert "held_by and grasp go together" in _refused(raw)


def test_unknown_fields_are_refused() -> None:
    raw = _raw()
    raw["colour"] = "red"
    assert "colour" in _refused(raw)


finite = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)
anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(), st.text(max_size=4), st.none(), st.lists(finite)
)


@settings(max_examples=200, deadline=None)
@given(
    pos=st.tuples(finite, finite, st.floats(0.0, 2.0)),
    quat=st.tuples(finite, finite, finite, finite).filter(lambda q: sum(x * x for x in q) > 1e-6),
    size=st.tuples(st.floats(0.01, 0.5), st.floats(0.01, 0.5), st.floats(0.01, 0.5)),
    n_robots=st.integers(1, 6),
    family=st.sampled_from(["random", "husky", "conveyor", "shelf"]),
)
def test_random_valid_scenes_round_trip(
    pos: tuple[float, float, float],
    quat: tuple[float, float, float, float],
    size: tuple[float, float, float],
    n_robots: int,
    family: str,
) -> None:
    raw = _raw()
    raw["family"] = family
    raw["objects"][0]["start"] = {"pos": list(pos), "quat": list(quat)}
    raw["objects"][0]["size"] = list(size)
    raw["robots"] = [dict(raw["robots"][0], id=f"r{i}") for i in range(n_robots)]
    scene = SceneConfig.model_validate(raw)
    assert abs(sum(x * x for x in scene.objects[0].start.quat) - 1.0) < 1e-9
    assert SceneConfig.model_validate_json(scene.model_dump_json()) == scene


@settings(max_examples=300, deadline=None)
@given(field=st.sampled_from(["size", "start", "goal", "id", "held_by"]), value=anything)
def test_arbitrary_garbage_gives_a_validation_error_never_a_crash(field: str, value: Any) -> None:
    raw = _raw()
    raw["objects"][0][field] = value
    with contextlib.suppress(ValidationError):
        SceneConfig.model_validate(raw)
