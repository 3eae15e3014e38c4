"""Training data from the store: drops stay with their original in the split; one original splits by configuration;
failures come with their configuration."""

from __future__ import annotations

import numpy as np

from schemas.records import ConfigurationRecord, PlanRecord
from services.dataset import PlanEntry
from services.dataset.store import DatasetStore
from services.learning import dataset
from tests.services.dataset import factory as f
from tests.services.learning import factory


def _replan(store: DatasetStore, parent: PlanRecord, shift: float) -> ConfigurationRecord:
    scene = f.scene(family="conveyor", robots=2, objects=2, shift=shift)
    config = ConfigurationRecord.from_scene(scene, parent_plan_id=parent.plan_id, drop_step=5)
    entries = [
        PlanEntry(PlanRecord.for_sequence(config, seq, seed=0, code_version="test", status="success",
                                          planning_time_s=0.1, makespan=factory.rule_makespan(seq, shift)))
        for seq in factory.sequences(("r0", "r1"), ("b0", "b1"))[:6]
    ]
    store.write_unit([config], entries)
    return config


def test_drops_fall_on_the_side_of_their_original(store: DatasetStore) -> None:
    originals = factory.fill(store, configs=5)
    for i, o in enumerate(originals):
        parent = next(p for p in store.list_plans(limit=1000) if p.configuration_id == o.configuration_id)
        _replan(store, parent, 0.5 + 0.01 * i)
    data = dataset.load(store, "conveyor")
    assert len(data.configuration_ids) == 10 and len(set(data.roots)) == 5
    split = dataset.split(data, seed=1)
    assert split.by == "root configuration" and len(split.test_roots) == 1
    assert not set(split.train.roots) & set(split.test.roots)
    assert len(split.test) == 32 + 6


def test_one_original_splits_by_configuration(store: DatasetStore) -> None:
    factory.fill(store, configs=1)
    parent = store.list_plans(limit=1)[0]
    _replan(store, parent, 0.3)
    split = dataset.split(dataset.load(store, "conveyor"), seed=0)
    assert split.by == "configuration"
    assert sorted([len(split.train), len(split.test)]) == [6, 32]


def _add_failures(store: DatasetStore, config: ConfigurationRecord, seqs: list, status: str = "failed") -> None:
    entries = [
        PlanEntry(PlanRecord.for_sequence(config, seq, seed=1, code_version="test", status=status,
                                          planning_time_s=0.2, makespan=None))
        for seq in seqs
    ]
    store.write_unit([config], entries)


def test_failures_are_loaded_with_their_configuration_and_follow_it_in_the_split(store: DatasetStore) -> None:
    originals = factory.fill(store, configs=5)
    seqs = factory.sequences(("r0", "r1"), ("b0", "b1"))
    for i, o in enumerate(originals):
        _add_failures(store, o, seqs[:1 + i], "failed" if i % 2 else "aborted")
    lonely = ConfigurationRecord.from_scene(f.scene(family="conveyor", robots=2, objects=2, shift=0.9))
    _add_failures(store, lonely, seqs[:3])  # no success: no pair to be part of
    assert dataset.load(store, "conveyor").failures is None
    data = dataset.load(store, "conveyor", with_failures=True)
    assert data.failures is not None and data.failure_groups is not None
    assert len(data.failure_groups) == 1 + 2 + 3 + 4 + 5
    assert lonely.configuration_id not in data.configuration_ids
    groups, n = np.unique(data.failure_groups, return_counts=True)
    counts = {data.configuration_ids[g]: int(k) for g, k in zip(groups, n, strict=True)}
    assert counts == {o.configuration_id: 1 + i for i, o in enumerate(originals)}
    split = dataset.split(data, seed=1)
    for side in (split.train, split.test):
        assert side.failure_groups is not None
        assert set(side.failure_groups.tolist()) == set(side.groups.tolist())
