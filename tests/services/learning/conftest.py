"""Learning fixtures: a synthetic store with a small trained model (seconds), on SQLite and PostgreSQL."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from retamp.settings import Settings
from schemas.records import ConfigurationRecord, ModelRecord
from services.dataset.store import DatasetStore
from services.learning.trainer import train_and_register
from services.learning.training import TrainParams
from tests.services.dataset.conftest import database_url, postgres_url  # noqa: F401
from tests.services.learning import factory

TINY = {"epochs": 4, "batch_size": 16, "d_model": 32, "layers": 1, "heads": 2, "members": 1}


@pytest.fixture
def store(tmp_path: Path) -> Iterator[DatasetStore]:
    s = DatasetStore(Settings(data=tmp_path / "data")).open()
    try:
        yield s
    finally:
        s.close()


@pytest.fixture
def backend_store(tmp_path: Path, database_url: str | None) -> Iterator[DatasetStore]:  # noqa: F811
    """A store on SQLite and, in a second run, on a PostgreSQL schema of its own."""
    s = DatasetStore(Settings(data=tmp_path / "data", database_url=database_url)).open()
    try:
        yield s
    finally:
        s.close()


@pytest.fixture
def configs(store: DatasetStore) -> list[ConfigurationRecord]:
    return factory.fill(store)


@pytest.fixture
def model(store: DatasetStore, configs: list[ConfigurationRecord]) -> ModelRecord:
    return train_and_register(store, TrainParams(scope="conveyor", **TINY)).record  # type: ignore[arg-type]
