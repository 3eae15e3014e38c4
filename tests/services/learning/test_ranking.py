"""Ranking with the active model: deterministic, batched, and clear about what does not fit."""

from __future__ import annotations

import pytest

from retamp.errors import InvalidInputError, UnknownNameError
from schemas import Sequence, Task
from schemas.records import ConfigurationRecord, ModelRecord
from services.dataset.store import DatasetStore
from services.learning.errors import NoActiveModelError, StaleFeaturesError
from services.learning.joint_replay import WAIT_REVISION
from services.learning.ranking import Ranker
from tests.services.learning import factory


def test_ranking_is_deterministic_for_a_fixed_model(
    store: DatasetStore, configs: list[ConfigurationRecord], model: ModelRecord
) -> None:
    scene = configs[0].scene_config()
    seqs = factory.sequences(("r0", "r1"), ("b0", "b1"))
    a = Ranker(store).rank(scene, seqs)
    b = Ranker(store).rank(scene, list(reversed(seqs)))
    assert a.model_version == model.version
    assert len(a.ranked) == len(seqs)
    predicted = [r.predicted_makespan for r in a.ranked]
    assert predicted == sorted(predicted)
    by_seq_a = {r.sequence: r.predicted_makespan for r in a.ranked}
    by_seq_b = {r.sequence: r.predicted_makespan for r in b.ranked}
    assert by_seq_a == pytest.approx(by_seq_b, abs=1e-3)
    again = Ranker(store).rank(scene, seqs)
    assert [r.predicted_makespan for r in again.ranked] == predicted


def test_errors_name_what_is_wrong(store: DatasetStore, configs: list[ConfigurationRecord], model: ModelRecord) -> None:
    scene = configs[0].scene_config()
    ranker = Ranker(store)
    with pytest.raises(UnknownNameError, match="known: conveyor, husky, random, shelf, unified"):
        ranker.rank(scene, None, scope="kitchen")
    with pytest.raises(NoActiveModelError, match="'unified'"):
        ranker.rank(scene, factory.sequences(("r0", "r1"), ("b0", "b1"))[:2], scope="unified")
    with pytest.raises(InvalidInputError, match="does not fit a 'conveyor' configuration"):
        ranker.rank(scene, None, scope="husky")
    unknown_robot = Sequence(tasks=(Task(type="pick", robots=("r9",), object="b0"),
                                    Task(type="pick", robots=("r0",), object="b1")))
    with pytest.raises(InvalidInputError, match=r"sequence 0 does not fit .*robot 'r9'"):
        ranker.rank(scene, [unknown_robot])
    one_box = Sequence(tasks=(Task(type="pick", robots=("r0",), object="b0"),))
    good = factory.sequences(("r0", "r1"), ("b0", "b1"))[0]
    with pytest.raises(InvalidInputError, match=r"sequence 1 does not fit .*still to move are \['b0', 'b1'\]"):
        ranker.rank(scene, [good, one_box])
    with pytest.raises(InvalidInputError, match="sequences is empty"):
        ranker.rank(scene, [])


def test_one_ranker_follows_a_model_swap_and_can_rank_with_a_version_it_names(
    store: DatasetStore, configs: list[ConfigurationRecord], model: ModelRecord
) -> None:
    from services.learning import registry
    from services.learning.trainer import train_and_register
    from services.learning.training import TrainParams
    from tests.services.learning.conftest import TINY

    scene = configs[0].scene_config()
    seqs = factory.sequences(("r0", "r1"), ("b0", "b1"))
    ranker = Ranker(store)
    assert ranker.rank(scene, seqs).model_version == model.version
    newer = train_and_register(store, TrainParams(scope="conveyor", **{**TINY, "seed": 7})).record  # type: ignore[arg-type]
    assert newer.version != model.version
    assert ranker.rank(scene, seqs).model_version == newer.version
    assert ranker.rank(scene, seqs, version=model.version).model_version == model.version
    registry.activate(store, model.version)
    assert ranker.rank(scene, seqs).model_version == model.version


def test_the_active_version_is_asked_again_only_after_a_commit(
    store: DatasetStore, configs: list[ConfigurationRecord], model: ModelRecord, monkeypatch: pytest.MonkeyPatch
) -> None:
    from services.learning import registry

    scene = configs[0].scene_config()
    seqs = factory.sequences(("r0", "r1"), ("b0", "b1"))
    asked: list[str] = []
    query = registry.active_version
    monkeypatch.setattr(registry, "active_version", lambda s, scope: asked.append(scope) or query(s, scope))
    ranker = Ranker(store)
    for _ in range(3):
        assert ranker.rank(scene, seqs).model_version == model.version
    assert asked == ["conveyor"]
    with DatasetStore(store.settings) as other:  # another engine on the same index, as another process has
        registry.activate(other, model.version)
    assert ranker.rank(scene, seqs).model_version == model.version
    assert asked == ["conveyor", "conveyor"]


@pytest.mark.parametrize("waits", [False, True], ids=["joint", "joint-and-waiting"])
def test_a_model_trained_with_the_replays_ranks_with_them(
    store: DatasetStore, configs: list[ConfigurationRecord], waits: bool
) -> None:
    from services.learning.features import columns
    from services.learning.trainer import train_and_register
    from services.learning.training import TrainParams
    from tests.services.learning.conftest import TINY

    params = TrainParams(scope="conveyor", joint_replay=True, waiting_replay=waits, **TINY)  # type: ignore[arg-type]
    model = train_and_register(store, params).record
    ranker = Ranker(store)
    names = columns(False, True, True, waits)
    arch = ranker.net(model).arch
    assert arch.n_features == len(names) and arch.prior_column == names.index("jspan")
    assert arch.prior_also == ((names.index("wspan"), names.index("w_blocked")) if waits else ())
    assert arch.wait_revision == (WAIT_REVISION if waits else None)
    scene = configs[0].scene_config()
    seqs = factory.sequences(("r0", "r1"), ("b0", "b1"))
    first = ranker.rank(scene, seqs, version=model.version)
    assert first.model_version == model.version and len(first.ranked) == len(seqs)
    assert [r.predicted_makespan for r in Ranker(store).rank(scene, seqs, version=model.version).ranked] == [
        r.predicted_makespan for r in first.ranked
    ]


def test_a_model_trained_on_another_revision_of_the_waiting_columns_is_refused(
    store: DatasetStore, configs: list[ConfigurationRecord]
) -> None:
    model = factory.stale_waiting_model(store)
    with pytest.raises(StaleFeaturesError, match=f"revision {WAIT_REVISION - 1} .* revision {WAIT_REVISION};"
                       " train a new one with `retamp train --scope conveyor --joint-replay --waiting-replay`"):
        Ranker(store).rank(configs[0].scene_config(), factory.sequences(("r0", "r1"), ("b0", "b1")))
    assert Ranker(store).record(model.version).active


def test_a_stored_architecture_without_a_revision_predates_the_stamp() -> None:
    from services.learning.model import Architecture

    stored = Architecture(n_features=9).to_dict()
    del stored["wait_revision"]
    assert Architecture.from_dict(stored).wait_revision == 1
    assert Architecture.from_dict(Architecture(n_features=9, wait_revision=2).to_dict()).wait_revision == 2


def test_the_waiting_replay_needs_the_joint_one() -> None:
    from services.learning.training import TrainParams

    with pytest.raises(InvalidInputError, match="waiting_replay needs joint_replay"):
        TrainParams(scope="conveyor", waiting_replay=True)
