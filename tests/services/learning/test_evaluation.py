"""The held-out ranking experiment: the same result whether one process plans the scenes or several."""

from __future__ import annotations

import math
from dataclasses import asdict, replace
from typing import Any

import numpy as np
import pytest

from retamp.errors import InvalidInputError
from schemas import Sequence, Task
from schemas.records import ModelRecord
from services.dataset.store import DatasetStore
from services.learning.evaluation import (
    ORACLE,
    Attempt,
    ConfigurationRun,
    EvalParams,
    Evaluation,
    estimated_attempts,
    run,
)
from services.planning.warmup import compile_scene

SCENE = compile_scene()
FOUR = [Sequence(tasks=(Task(type="pick", object=o, robots=(r,)),)) for o in "ab" for r in ("vacuum", "gripper")]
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


def test_progress_expects_the_kept_configurations_mean_for_those_still_to_plan() -> None:
    params = replace(PARAMS, configs=5, candidates=100, repeats=10)
    assert estimated_attempts(params, [], 0) == 5 * 1000
    # two configurations of 12 and 30 sequences planned 10 times, one skipped after its first repeat of 8
    assert estimated_attempts(params, [120, 300], 8) == 8 + 420 + 3 * 210
    assert estimated_attempts(params, [120] * 5, 0) == 600


def test_workers_out_of_range_are_refused() -> None:
    with pytest.raises(InvalidInputError, match=r"workers is 0; allowed range is \[1, 64\]"):
        replace(PARAMS, workers=0)


def attempts(*makespans: int | None) -> list[Attempt]:
    return [Attempt(m, 0.1) for m in makespans]


def test_the_oracle_orders_each_repeat_by_the_median_of_the_other_repeats() -> None:
    repeats = [attempts(40, 20, None, 10), attempts(30, 25, None, 12), attempts(35, 10, None, 50)]
    run_ = ConfigurationRun(SCENE, FOUR, 4, repeats, {}, [np.arange(4)] * 3)
    # repeat 0 by the medians of repeats 1 and 2 (32.5, 17.5, never planned, 31); repeat 2 by 0 and 1
    assert run_.oracle_order(0).tolist() == [1, 3, 0, 2]
    assert run_.oracle_order(2).tolist() == [3, 1, 0, 2]
    assert run_.order("predicted", 1, ORACLE).tolist() == [1, 3, 0, 2]
    metrics = run_.metrics(ORACLE)
    assert metrics["spearman"] == pytest.approx(1.0) and metrics["planned_candidates"] == 3
    # the best plan of every repeat comes second in the oracle's order; in the original order fourth, fourth, second
    assert metrics["time_to_best_s_predicted"] == pytest.approx(0.2)
    assert metrics["time_to_best_s_original"] == pytest.approx(0.4)
    assert metrics["speedup_vs_random"] == pytest.approx(2.0)
    assert ConfigurationRun(SCENE, FOUR, 4, repeats[:1], {}, []).oracle_order(0).tolist() == [0, 1, 2, 3]


def test_repeatability_compares_each_repeat_with_the_median_of_the_others() -> None:
    same = [attempts(10, 20, 30, 40), attempts(11, 21, 29, 41), attempts(10, 22, 31, 39)]
    run_ = ConfigurationRun(SCENE, FOUR, 4, same, {}, [])
    assert run_.repeatability() == pytest.approx(1.0)
    shuffled = [attempts(10, 20, 30, 40), attempts(40, 30, 20, 10), attempts(10, 20, 30, 40)]
    # repeat 0 against the median of (reversed, same): ties of two; repeat 1 against 0 and 2: ρ = −1
    assert ConfigurationRun(SCENE, FOUR, 4, shuffled, {}, []).repeatability() < 0.5
    assert math.isnan(ConfigurationRun(SCENE, FOUR, 4, same[:1], {}, []).repeatability())
    assert math.isnan(ConfigurationRun(SCENE, FOUR, 4, [attempts(10, None, None, 40)] * 2, {}, []).repeatability())
