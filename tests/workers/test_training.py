"""The training task: trains when asked or when enough new plans came in; a redelivery trains nothing new."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from api.app import create_app
from retamp.settings import Settings
from services.dataset.store import DatasetStore
from services.learning import registry
from tests.services.dataset import factory as records
from tests.services.learning import factory
from tests.workers.conftest import Worker
from tests.workers.test_integration import AUTH, wait_for, wait_for_workers
from workers.app import create_celery


def test_the_training_task_refits_on_request_and_on_the_threshold(tmp_path: Path) -> None:
    settings = Settings(data=tmp_path / "data", retrain_threshold=100)
    app = create_celery(settings, eager=True)
    task = app.tasks["retamp.train"]
    try:
        with DatasetStore(settings) as store:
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
    finally:
        app.close_store()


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
