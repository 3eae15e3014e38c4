"""The ranking data builder plans many drawn candidates of each configuration, stores them, and resumes."""

from __future__ import annotations

from itertools import islice

import pytest

from retamp.errors import InvalidInputError
from schemas.records import PlanFilter
from services.dataset.store import DatasetStore
from services.learning.candidate_data import CandidateDataParams, build
from services.learning.evaluation import EvalParams, held_out_scenes


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(InvalidInputError, match="unknown family"):
        CandidateDataParams("kitchen", 1)
    with pytest.raises(InvalidInputError, match="candidates is 1"):
        CandidateDataParams("random", 1, candidates=1)


def test_every_drawn_candidate_is_stored_once_and_a_rerun_adds_nothing(store: DatasetStore) -> None:
    params = CandidateDataParams("random", configs=2, candidates=3, sequence_budget_s=2.0)
    first = build(store, params)
    plans = store.list_plans(PlanFilter(family="random"), limit=100)  # type: ignore[arg-type]
    assert first.attempts == len(plans) > 0
    assert first.successes == sum(p.status == "success" for p in plans)
    per_config: dict[str, int] = {}
    for p in plans:
        per_config[p.configuration_id] = per_config.get(p.configuration_id, 0) + 1
        assert (p.makespan is not None) == (p.status == "success")
    assert all(2 <= n <= 3 for n in per_config.values())
    again = build(store, params)
    assert again.attempts == 0 and again.skipped == params.configs
    assert len(store.list_plans(PlanFilter(family="random"), limit=100)) == len(plans)  # type: ignore[arg-type]


def test_training_scenes_are_not_the_evaluation_scenes(store: DatasetStore) -> None:
    params = CandidateDataParams("random", configs=2)
    held_out = list(islice(held_out_scenes(store, EvalParams(family="random", configs=2)), 4))
    assert held_out
    assert {params.scene_seed(i) for i in range(2)}.isdisjoint(s.seed for s in held_out)
