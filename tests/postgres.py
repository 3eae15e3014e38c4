"""The PostgreSQL test server (127.0.0.1:5432, database ``test``) and a fresh schema per test.

A test's schema (``retamp_test_<random>``) is reached through the connection's ``search_path`` and dropped
afterwards. An unreachable server fails the tests; ``RETAMP_SKIP_POSTGRES=1`` skips them instead;
``RETAMP_TEST_POSTGRES_URL`` names another server.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from sqlalchemy import create_engine, text

PG_HOST = "127.0.0.1:5432"
PG_DATABASE = "test"
PG_USERS = ("postgres", "root")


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


def admin_url() -> str:
    """A URL of the test server for a user that can create schemas (skips or fails the test otherwise)."""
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
        "RETAMP_SKIP_POSTGRES=1 to skip the PostgreSQL tests."
    )


@contextmanager
def fresh_schema(admin: str) -> Iterator[str]:
    """A URL whose ``search_path`` is a new schema of its own, dropped on exit."""
    schema = f"retamp_test_{uuid.uuid4().hex[:12]}"
    engine = create_engine(admin)
    with engine.begin() as conn:
        conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    try:
        yield f"{admin}?options=-csearch_path%3D{schema}"
    finally:
        with engine.begin() as conn:
            conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        engine.dispose()
