"""Failed sequences as pairs of the pairwise objective: each slower than every success of its configuration."""

from __future__ import annotations

import pytest
import torch

from retamp.errors import InvalidInputError
from schemas.records import ConfigurationRecord, PlanRecord
from services.dataset import PlanEntry
from services.dataset.store import DatasetStore
from services.learning import dataset
from services.learning.targets import failure_pairs, scale, unscale
from services.learning.training import TrainParams, train
from tests.services.dataset import factory as f
from tests.services.learning import factory


def test_the_failure_pair_loss_grows_when_a_failure_is_predicted_faster_than_a_success() -> None:
    y_max = 500.0
    success = scale(torch.tensor([100.0, 200.0]), y_max)
    groups = torch.tensor([0, 1])
    ordered = failure_pairs(success, groups, scale(torch.tensor([300.0]), y_max), torch.tensor([0]), y_max)
    reversed_ = failure_pairs(success, groups, scale(torch.tensor([50.0]), y_max), torch.tensor([0]), y_max)
    assert float(ordered) < 0.01 < 1.0 < float(reversed_)
    unpaired = failure_pairs(success, groups, scale(torch.tensor([50.0]), y_max), torch.tensor([7]), y_max)
    assert float(unpaired) == 0.0


def test_failures_last_needs_the_pairwise_objective() -> None:
    with pytest.raises(InvalidInputError, match="failures_last needs the pairwise objective"):
        TrainParams(scope="conveyor", objective="mse", failures_last=True)


def _picks_succeed_handovers_fail(store: DatasetStore, configs: int) -> None:
    for i in range(configs):
        shift = 0.02 * i
        config = ConfigurationRecord.from_scene(f.scene(family="conveyor", robots=2, objects=2, shift=shift))
        entries = []
        for seq in factory.sequences(("r0", "r1"), ("b0", "b1")):
            picks = all(t.type == "pick" for t in seq.tasks)
            record = PlanRecord.for_sequence(
                config, seq, seed=0, code_version="test", status="success" if picks else "failed",
                planning_time_s=0.1, makespan=factory.rule_makespan(seq, shift) if picks else None,
            )
            entries.append(PlanEntry(record))
        store.write_unit([config], entries)


def test_a_network_trained_with_failures_last_ranks_them_after_the_successes(store: DatasetStore) -> None:
    _picks_succeed_handovers_fail(store, configs=6)
    split = dataset.split(dataset.load(store, "conveyor", with_failures=True), seed=0)
    params = TrainParams(scope="conveyor", objective="pairwise", failures_last=True, epochs=30, batch_size=16,
                         d_model=32, heads=2, members=1, early_stop=False)
    net = train(split, params).net
    for side in (split.train, split.test):
        assert side.failures is not None and side.failure_groups is not None
        with torch.no_grad():
            ok = unscale(net(torch.from_numpy(side.features.x), torch.from_numpy(side.features.padding)), net.y_max)
            bad = unscale(net(torch.from_numpy(side.failures.x), torch.from_numpy(side.failures.padding)), net.y_max)
        same = side.groups[:, None] == side.failure_groups[None, :]
        right = (ok.numpy()[:, None] < bad.numpy()[None, :])[same]
        assert right.mean() > 0.9, right.mean()
