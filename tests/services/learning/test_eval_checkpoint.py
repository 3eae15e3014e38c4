"""An interrupted evaluation goes on where it stopped, with the configurations it had planned."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from retamp.errors import InvalidInputError
from services.dataset.store import DatasetStore
from services.learning import evaluation
from services.learning.eval_checkpoint import FILE, Checkpoint
from services.learning.evaluation import EvalParams, Evaluation, SceneJob, SceneOutcome, run

PARAMS = EvalParams(family="conveyor", configs=2, candidates=3, repeats=2, sequence_budget_s=2.0, min_valid=0)
PLAN_SCENE = evaluation.plan_scene


class _StoppedError(Exception):
    """Stands for Ctrl-C or a stopped machine in the middle of planning a configuration."""


def _planning_recorded(monkeypatch: pytest.MonkeyPatch, stop_at: int | None = None) -> list[int]:
    """Record the index of every job planned; raise :class:`_StoppedError` when job ``stop_at`` comes."""
    planned: list[int] = []

    def plan(job: SceneJob, tick: Any = None) -> SceneOutcome:
        if job.index == stop_at:
            raise _StoppedError
        planned.append(job.index)
        return PLAN_SCENE(job, tick)

    monkeypatch.setattr(evaluation, "plan_scene", plan)
    return planned


def _stopped_in_the_second_configuration(
    store: DatasetStore, folder: Path, monkeypatch: pytest.MonkeyPatch
) -> list[int]:
    """An evaluation with its checkpoint in ``folder`` stopped while planning job 1; the jobs it planned."""
    planned = _planning_recorded(monkeypatch, stop_at=1)
    with pytest.raises(_StoppedError):
        run(store, PARAMS, [], baselines_only=True, checkpoint=Checkpoint.open(folder, PARAMS))
    return planned


def _facts(e: Evaluation) -> list[Any]:
    return [(r.scene.content_hash(), [s.model_dump_json() for s in r.candidates],
             [[a.makespan for a in rep] for rep in r.attempts], [o.tolist() for o in r.random_orders])
            for r in e.runs]


def test_a_stopped_evaluation_resumes_with_the_configurations_it_planned(
    store: DatasetStore, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert _stopped_in_the_second_configuration(store, tmp_path, monkeypatch) == [0]
    assert Checkpoint.open(tmp_path, PARAMS).stored == 1
    stored = json.loads((tmp_path / FILE).read_text())["outcomes"][0]["attempts"]

    planned = _planning_recorded(monkeypatch)
    ticks: list[int] = []
    checkpoint = Checkpoint.open(tmp_path, replace(PARAMS, workers=2))  # workers do not change the outcome
    resumed = run(store, PARAMS, [], lambda done, total, detail: ticks.append(done), baselines_only=True,
                  checkpoint=checkpoint)
    assert planned == [1] and checkpoint.resumed == 1 and checkpoint.previous_wall_s > 0
    assert [[a.compute_s for a in rep] for rep in resumed.runs[0].attempts] == [
        [a["compute_s"] for a in rep] for rep in stored
    ]
    assert ticks[-1] == sum(len(rep) for r in resumed.runs for rep in r.attempts)
    assert len(json.loads((tmp_path / FILE).read_text())["outcomes"]) == 2

    monkeypatch.undo()
    assert _facts(resumed) == _facts(run(store, PARAMS, [], baselines_only=True))


def test_a_partial_evaluation_of_other_parameters_is_refused_and_kept(
    store: DatasetStore, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _stopped_in_the_second_configuration(store, tmp_path, monkeypatch)
    before = (tmp_path / FILE).read_bytes()
    with pytest.raises(InvalidInputError, match="planned with repeats=2; run the same command to go on"):
        Checkpoint.open(tmp_path, replace(PARAMS, repeats=3))
    assert (tmp_path / FILE).read_bytes() == before
    (tmp_path / FILE).write_text("{not json")
    with pytest.raises(InvalidInputError, match="delete it to start afresh"):
        Checkpoint.open(tmp_path, PARAMS)


def test_configurations_no_longer_held_out_in_that_order_are_planned_again(
    store: DatasetStore, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _stopped_in_the_second_configuration(store, tmp_path, monkeypatch)
    doc = json.loads((tmp_path / FILE).read_text())
    doc["outcomes"][0]["configuration_id"] = "0" * 64  # as if the index now held the scene planned first
    (tmp_path / FILE).write_text(json.dumps(doc))
    planned = _planning_recorded(monkeypatch)
    checkpoint = Checkpoint.open(tmp_path, PARAMS)
    again = run(store, PARAMS, [], baselines_only=True, checkpoint=checkpoint)
    assert planned == [0, 1] and checkpoint.resumed == 0
    ids = [o["configuration_id"] for o in json.loads((tmp_path / FILE).read_text())["outcomes"]]
    assert ids == [r.scene.content_hash() for r in again.runs]
