"""The training task: trains when asked or when enough new plans came in; a redelivery trains nothing new."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from retamp.settings import Settings
from schemas.records import PlanFilter
from services.dataset.store import DatasetStore
from services.learning import registry
from services.learning.features import columns
from services.pipeline.params import JOB_KIND, GenerateParams, planned_units
from tests.services.dataset import factory as records
from tests.services.learning import factory
from tests.workers.conftest import Worker
from tests.workers.test_integration import AUTH, wait_for, wait_for_workers
from workers.app import RetampCelery, create_celery
from workers.dispatch import submit
from workers.tasks.jobs import START_JOB
from workers.tasks.training import TRAIN


@contextmanager
def eager_app(tmp_path: Path, threshold: int) -> Iterator[RetampCelery]:
    """An eager Celery app on a data folder of its own, with the given refit threshold."""
    app = create_celery(Settings(data=tmp_path / "data", retrain_threshold=threshold), eager=True)
    try:
        yield app
    finally:
        app.close_store()


def test_the_training_task_refits_on_request_and_on_the_threshold(tmp_path: Path) -> None:
    with eager_app(tmp_path, 100) as app:
        task = app.tasks["retamp.train"]
        with DatasetStore(app.settings) as store:
            factory.fill(store, configs=2)
            assert task.apply(args=["conveyor", False, 2, "mse", "r0"]).get() == "up to date"  # 64 new plans < 100
            assert registry.list_models(store, "conveyor") == []
            assert task.apply(args=["conveyor", True, 2, "mse", "r1"]).get().startswith("conveyor-")
            assert len(registry.list_models(store, "conveyor")) == 1
            first = registry.active(store, "conveyor").version
            assert task.apply(args=["conveyor", True, 2, "mse", "r1"]).get() == first
            assert task.apply(args=["conveyor", False, 2, "mse", "r2"]).get() == "up to date"
            factory.fill(store, configs=6)
            assert task.apply(args=["conveyor", False, 2, "mse", "r3"]).get() not in ("up to date", first)
            assert len(registry.list_models(store, "conveyor")) == 2
            assert registry.active(store, "conveyor").plans_seen == 6 * 32
            joint = task.apply(args=["conveyor", True, 2, "mse", "r4", True]).get()
            width = json.loads(registry.get(store, joint).architecture)["n_features"]
            assert width == len(columns(False, True, True)) == len(columns(False, True)) + 2


def test_a_finished_job_asks_for_the_refits_of_its_family_and_the_unified_model(tmp_path: Path) -> None:
    with eager_app(tmp_path, 1) as app:
        store = app.store()
        params = GenerateParams(family="random", configs=2, drops=0, plans=2, depth=0, robots=2, objects=2, seed=3,
                                budget_s=5.0)
        job = store.create_job(JOB_KIND, params.to_json(), total=planned_units(params))
        submit(app, START_JOB, job.job_id)
        assert store.get_job(job.job_id).state == "done"
        plans = registry.count_plans_of(store, "random")
        roots = {p.configuration_id for p in store.list_plans(PlanFilter(status="success"), limit=1000)}
        if len(roots) < 2:
            pytest.skip("the sampled job stored plans of fewer than two configurations")  # pragma: no cover
        for scope in ("random", "unified"):
            model = registry.active(store, scope)
            assert model.plans_seen == plans and model.objective == "pairwise"
        assert app.tasks[TRAIN].apply(args=["random", False, 2, "mse", ""]).get() == "up to date"


def test_an_automatic_refit_of_too_little_data_is_reported_not_raised(tmp_path: Path) -> None:
    with eager_app(tmp_path, 1) as app:
        with DatasetStore(app.settings) as store:
            factory.fill(store, configs=1)
        answer = app.tasks[TRAIN].apply(args=["conveyor", False, 2, "mse", ""]).get()
        assert answer.startswith("not trained:") and "split" in answer
        forced = app.tasks[TRAIN].apply(args=["conveyor", True, 2, "mse", ""])
        assert forced.failed()


def test_post_models_train_reaches_a_real_training_worker(production: Settings, start_worker: Worker) -> None:
    """Redis broker, PostgreSQL index, ``retamp worker --queues training``: the model appears in /models."""
    with DatasetStore(production) as store:
        factory.fill(store, configs=3)
    start_worker(queues="training")
    wait_for_workers(production, 1)
    with TestClient(create_app(production)) as client:
        res = client.post("/models/train", json={"scope": "conveyor", "epochs": 2}, headers=AUTH)
        assert res.status_code == 202
        models = wait_for(lambda: client.get("/models").json(), 120, "the trained model")
        assert len(models) == 1 and models[0]["active"] and models[0]["plans_seen"] == 3 * 32
        scene = records.scene(family="conveyor", robots=2, objects=2).model_dump(mode="json")
        seqs = [s.model_dump(mode="json") for s in factory.sequences(("r0", "r1"), ("b0", "b1"))]
        ranked = client.post("/rank", json={"configuration": scene, "sequences": seqs})
        assert ranked.status_code == 200 and ranked.json()["model_version"] == models[0]["version"]
