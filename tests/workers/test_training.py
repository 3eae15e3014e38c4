"""The training task: trains when asked or when enough new plans came in; a redelivery trains nothing new."""

from __future__ import annotations

from pathlib import Path

from retamp.settings import Settings
from services.dataset.store import DatasetStore
from services.learning import registry
from tests.services.learning import factory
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
