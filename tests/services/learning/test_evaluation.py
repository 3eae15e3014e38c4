"""The held-out ranking experiment: the same result whether one process plans the scenes or several."""

from __future__ import annotations

from dataclasses import asdict, replace
from typing import Any

import pytest

from retamp.errors import InvalidInputError
from schemas.records import ModelRecord
from services.dataset.store import DatasetStore
from services.learning.evaluation import EvalParams, Evaluation, run

PARAMS = EvalParams(family="conveyor", configs=2, candidates=3, repeats=2, sequence_budget_s=2.0, min_valid=2)


def _facts(evaluation: Evaluation, version: str) -> tuple[list[Any], list[Any]]:
    runs = [
        (r.scene.content_hash(), [s.model_dump_json() for s in r.candidates],
         [[a.makespan for a in repeat] for repeat in r.attempts], r.predictions[version].tolist(),
         [o.tolist() for o in r.random_orders])
        for r in evaluation.runs
    ]
    return runs, [asdict(s) for s in evaluation.skipped]


def test_two_workers_plan_the_same_configurations_as_one(store: DatasetStore, model: ModelRecord) -> None:
    ticks: list[int] = []
    one = run(store, PARAMS, [model])
    two = run(store, replace(PARAMS, workers=2), [model], lambda done, total, detail: ticks.append(done))
    assert len(two.runs) == PARAMS.configs
    assert _facts(two, model.version) == _facts(one, model.version)
    assert all(a.compute_s > 0 for r in two.runs for repeat in r.attempts for a in repeat)
    planned = sum(len(repeat) for r in two.runs for repeat in r.attempts)
    assert ticks == sorted(ticks) and ticks[-1] >= planned


def test_workers_out_of_range_are_refused() -> None:
    with pytest.raises(InvalidInputError, match=r"workers is 0; allowed range is \[1, 64\]"):
        replace(PARAMS, workers=0)
