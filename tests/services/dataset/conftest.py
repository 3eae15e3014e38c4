"""The store tests run on SQLite and on the PostgreSQL server at 127.0.0.1:5432 (database ``test``).

Each PostgreSQL test gets a schema of its own (``retamp_test_<random>``, reached through the connection's
``search_path``), dropped afterwards. An unreachable server fails the tests; ``RETAMP_SKIP_POSTGRES=1``
skips them instead. ``RETAMP_TEST_POSTGRES_URL`` names another server.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text

from retamp.settings import Settings
from services.dataset import DatasetStore

PG_HOST = "127.0.0.1:5432"
PG_DATABASE = "test"
PG_USERS = ("postgres", "root")
BACKENDS = ("sqlite", "postgresql")


def _reachable(url: str) -> str | None:
    """None when ``select 1`` works at ``url``, else the error."""
    engine = create_engine(url, connect_args={"connect_timeout": 3})
    try:
        with engine.connect() as conn:
            conn.execute(text("select 1"))
        return None
    except Exception as exc:
        return f"{type(exc).__name__}: {exc}".splitlines()[0]
    finally:
        engine.dispose()


@pytest.fixture(scope="session")
def postgres_url() -> str:
    """A URL of the test server for a user that can create schemas."""
    if os.environ.get("RETAMP_SKIP_POSTGRES") == "1":
        pytest.skip("RETAMP_SKIP_POSTGRES=1: PostgreSQL tests skipped")
    candidates = [os.environ["RETAMP_TEST_POSTGRES_URL"]] if os.environ.get("RETAMP_TEST_POSTGRES_URL") else [
        f"postgresql+psycopg://{user}@{PG_HOST}/{PG_DATABASE}" for user in PG_USERS
    ]
    errors = []
    for url in candidates:
        error = _reachable(url)
        if error is None:
            return url
        errors.append(f"{url}: {error}")
    pytest.fail(
        "PostgreSQL is not reachable (" + "; ".join(errors) + "). Start it (.ci/run does) or set "
        "RETAMP_SKIP_POSTGRES=1 to skip the PostgreSQL half of the store tests."
    )


@pytest.fixture(params=BACKENDS)
def database_url(request: pytest.FixtureRequest) -> Iterator[str | None]:
    """None (the default SQLite index in the data folder) or a fresh PostgreSQL schema."""
    if request.param == "sqlite":
        yield None
        return
    admin_url: str = request.getfixturevalue("postgres_url")
    schema = f"retamp_test_{uuid.uuid4().hex[:12]}"
    admin = create_engine(admin_url)
    with admin.begin() as conn:
        conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    try:
        yield f"{admin_url}?options=-csearch_path%3D{schema}"
    finally:
        with admin.begin() as conn:
            conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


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
