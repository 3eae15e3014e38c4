"""The units of work: pure functions of the job and ids in the index, idempotent, counted to the total."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from retamp.errors import InvalidInputError
from retamp.settings import Settings
from schemas.records import ConfigurationRecord
from services.dataset.store import DatasetStore
from services.pipeline.params import GenerateParams, planned_units, subtree_units
from services.pipeline.units import drop_offset, drop_unit, plan_unit, root_configuration
from tests.conftest import one_arm_scene

PARAMS = GenerateParams(family="random", drops=2, plans=1, depth=1, seed=4, budget_s=3.0, robots=1, objects=1)


@pytest.fixture
def store(tmp_path: Path) -> Iterator[DatasetStore]:
    s = DatasetStore(Settings(data=tmp_path / "data")).open()
    yield s
    s.close()


def test_units_of_a_tree_add_up_to_the_planned_total() -> None:
    p = GenerateParams(family="husky", configs=3, drops=2, depth=2)
    assert subtree_units(p, 2) == 1 and subtree_units(p, 1) == 3 and subtree_units(p, 0) == 7
    assert planned_units(p) == 3 * 7
    assert planned_units(GenerateParams(family="husky", configs=2, drops=0, depth=3)) == 2


def test_params_round_trip_through_json_and_refuse_unknown_keys() -> None:
    p = GenerateParams(family="random", roots=("a" * 64,), seed=3, budget_s=2)
    assert GenerateParams.from_json(p.to_json()) == p and p.to_json()["budget_s"] == 2.0
    with pytest.raises(InvalidInputError, match="unknown job parameters"):
        GenerateParams.from_json({"family": "random", "colour": 1})
    with pytest.raises(InvalidInputError, match="64 lowercase hex"):
        GenerateParams(family="random", roots=("nope",))
    with pytest.raises(InvalidInputError, match="configs is 2 but 1 root"):
        GenerateParams(family="random", configs=2, roots=("a" * 64,))


def test_plan_and_drop_units_run_twice_store_once(store: DatasetStore) -> None:
    config = root_configuration(PARAMS, store, 0)
    assert root_configuration(PARAMS, store, 0).configuration_id == config.configuration_id
    first = plan_unit(PARAMS, store, config)
    assert first.new and first.best is not None and first.trajectory is not None
    plans = store.count_plans()
    again = plan_unit(PARAMS, store, config)
    assert again.best is not None and again.best.plan_id == first.best.plan_id
    assert not again.new and store.count_plans() == plans

    dropped = drop_unit(PARAMS, store, first.best)
    assert dropped.new and len(dropped.children) + dropped.infeasible + dropped.missing == PARAMS.drops
    configurations = store.stats().configurations
    redone = drop_unit(PARAMS, store, first.best)
    assert not redone.new and [c.configuration_id for c in redone.children] == [
        c.configuration_id for c in dropped.children
    ]
    assert store.stats().configurations == configurations
    for child in dropped.children:
        stored = store.get_configuration(child.configuration_id)
        assert stored.parent_plan_id == first.best.plan_id
        assert drop_offset(store, stored) == stored.drop_step


def test_a_configuration_with_nothing_left_to_do_is_stored_without_plans(store: DatasetStore) -> None:
    scene = one_arm_scene()
    done = scene.model_copy(update={"objects": [scene.objects[0].model_copy(update={"start": scene.objects[0].goal})]})
    config = ConfigurationRecord.from_scene(done)
    planned = plan_unit(PARAMS, store, config)
    assert planned.plans == 0 and planned.best is None and planned.reason == "every object is already at its goal"
    assert store.get_configuration(config.configuration_id) is not None
