"""The SQL engine: SQLite by default (WAL, ``synchronous=FULL``, real transactions), PostgreSQL by URL."""

from __future__ import annotations

from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import Connection, make_url

from retamp.settings import Settings
from services.dataset.layout import INDEX_FILE

SQLITE_BUSY_TIMEOUT_S = 30.0
BEGIN_OPTION = "sqlite_begin"
"""Execution option naming the SQLite ``BEGIN`` mode (``DEFERRED`` or ``IMMEDIATE``) of a transaction."""


def database_url(settings: Settings) -> str:
    """``settings.database_url``, else the SQLite index inside the data folder."""
    if settings.database_url:
        return settings.database_url
    return f"sqlite:///{(settings.data / INDEX_FILE).resolve()}"


def make_engine(url: str) -> Engine:
    """An engine for ``url``; SQLite connections get the pragmas of a durable, concurrent index."""
    parsed = make_url(url)
    if parsed.get_backend_name() != "sqlite":
        return create_engine(url, pool_pre_ping=True)
    engine = create_engine(url, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S})
    event.listen(engine, "connect", _sqlite_connect)
    event.listen(engine, "begin", _sqlite_begin)
    return engine


def writer(engine: Engine) -> Engine:
    """The engine whose transactions take SQLite's write lock at ``BEGIN`` (no lock upgrade, no
    ``SQLITE_BUSY`` mid-transaction); on other backends the same engine."""
    if engine.dialect.name != "sqlite":
        return engine
    return engine.execution_options(**{BEGIN_OPTION: "IMMEDIATE"})


def _sqlite_connect(dbapi_connection: Any, _record: Any) -> None:
    # Let SQLAlchemy, not the sqlite3 module, issue BEGIN, so DDL and reads are transactional too.
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=FULL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute(f"PRAGMA busy_timeout={int(SQLITE_BUSY_TIMEOUT_S * 1000)}")
    finally:
        cursor.close()


def _sqlite_begin(conn: Connection) -> None:
    mode = conn.get_execution_options().get(BEGIN_OPTION, "DEFERRED")
    conn.exec_driver_sql(f"BEGIN {mode}")
