"""The store tests run on SQLite and on the PostgreSQL test server, each PostgreSQL test in a schema of
its own (see :mod:`tests.postgres`)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from retamp.settings import Settings
from services.dataset import DatasetStore
from tests.postgres import admin_url, fresh_schema

BACKENDS = ("sqlite", "postgresql")


@pytest.fixture(scope="session")
def postgres_url() -> str:
    """A URL of the test server for a user that can create schemas."""
    return admin_url()


@pytest.fixture(params=BACKENDS)
def database_url(request: pytest.FixtureRequest) -> Iterator[str | None]:
    """None (the default SQLite index in the data folder) or a fresh PostgreSQL schema."""
    if request.param == "sqlite":
        yield None
        return
    with fresh_schema(request.getfixturevalue("postgres_url")) as url:
        yield url


@pytest.fixture
def settings(tmp_path: Path, database_url: str | None) -> Settings:
    return Settings(data=tmp_path / "data", database_url=database_url)


@pytest.fixture
def store(settings: Settings) -> Iterator[DatasetStore]:
    s = DatasetStore(settings).open()
    try:
        yield s
    finally:
        s.close()
