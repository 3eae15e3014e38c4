"""``sample``: deterministic in the seed, overrides checked against each family's limits."""

from __future__ import annotations

import pytest

from retamp.errors import InvalidInputError, SamplingError, UnknownNameError
from services.scenes.feasibility import MAX_GRASP_WIDTH
from services.scenes.registry import family_names, get_family
from services.scenes.sampling import configure, sample


@pytest.mark.parametrize("family", family_names())
def test_same_seed_gives_identical_json(family: str) -> None:
    assert sample(family, 7).model_dump_json() == sample(family, 7).model_dump_json()


@pytest.mark.parametrize("family", family_names())
def test_different_seeds_give_different_scenes(family: str) -> None:
    scenes = {sample(family, seed).model_dump_json(exclude={"seed"}) for seed in range(5)}
    assert len(scenes) == 5


def test_sampled_scene_carries_its_seed_and_family() -> None:
    scene = sample("conveyor", 12345)
    assert scene.seed == 12345 and scene.family == "conveyor"


def test_unknown_family_error_lists_the_names() -> None:
    with pytest.raises(UnknownNameError, match="known: conveyor, husky, random, shelf"):
        sample("kitchen", 0)


@pytest.mark.parametrize(("robots", "objects"), [(1, 1), (3, 2), (4, 4)])
def test_counts_override_the_random_family(robots: int, objects: int) -> None:
    scene = sample("random", 3, robots=robots, objects=objects)
    assert (len(scene.robots), len(scene.objects)) == (robots, objects)


def test_count_range_override() -> None:
    counts = {len(sample("random", s, robots=(2, 3)).robots) for s in range(12)}
    assert counts == {2, 3}


@pytest.mark.parametrize(
    ("family", "overrides", "allowed"),
    [
        ("random", {"robots": 5}, "1 to 4 robots"),
        ("random", {"robots": 0}, "1 to 4 robots"),
        ("random", {"objects": 9}, "1 to 4 objects"),
        ("husky", {"robots": 3}, "exactly 2 robots"),
        ("husky", {"objects": 4}, "1 to 3 objects"),
        ("conveyor", {"robots": 2}, "exactly 4 robots"),
        ("shelf", {"objects": (0, 2)}, "1 to 3 objects"),
    ],
)
def test_out_of_range_counts_name_the_allowed_range(family: str, overrides: dict[str, object], allowed: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        sample(family, 0, **overrides)  # type: ignore[arg-type]
    assert family in str(err.value) and allowed in str(err.value)


def test_non_integer_count_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="count"):
        sample("random", 0, robots="two")


def test_unknown_override_lists_the_parameters() -> None:
    with pytest.raises(UnknownNameError) as err:
        sample("husky", 0, table_hight=0.5)
    assert "table_hight" in str(err.value) and "table_size" in str(err.value)


def test_mistyped_override_is_refused_by_name() -> None:
    with pytest.raises(InvalidInputError, match="reach"):
        configure(get_family("random"), reach=0.5)
    with pytest.raises(InvalidInputError, match="box_size"):
        configure(get_family("random"), box_size=(0.04, 0.8))


def test_gripper_override_gives_boxes_the_gripper_can_close_across() -> None:
    for seed in range(5):
        scene = sample("random", seed, end_effector="gripper")
        assert {r.end_effector for r in scene.robots} == {"gripper"}
        assert all(min(o.size[:2]) <= MAX_GRASP_WIDTH for o in scene.objects)


def test_infeasible_family_settings_raise_sampling_error_with_reasons() -> None:
    # boxes 1.2-1.3 m from every base: out of any UR5e's reach
    with pytest.raises(SamplingError) as err:
        sample("random", 0, tries=3, robots=1, reach=(1.2, 1.3), workspace_margin=1.4)
    message = str(err.value)
    assert "3 tries" in message and "no collision-free IK" in message and "r0" in message


def test_tries_must_be_positive() -> None:
    with pytest.raises(InvalidInputError, match="tries"):
        sample("random", 0, tries=0)


def test_negative_seed_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="seed"):
        sample("random", -1)
