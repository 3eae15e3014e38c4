"""The SQL engine: SQLite by default (WAL, ``synchronous=FULL``, real transactions), PostgreSQL by URL."""

from __future__ import annotations

import os
import sqlite3
import threading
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


class CommitWatch:
    """SQLite's ``PRAGMA data_version`` of one database file, read on a connection of its own that never writes:
    it changes whenever any other connection (another process's included) commits to the file, so a cache of
    what the file holds can tell in microseconds whether it may have changed. Safe to share between threads; a
    connection is not carried over a fork (a child opens its own)."""

    def __init__(self, database: str, timeout_s: float = SQLITE_BUSY_TIMEOUT_S) -> None:
        self.database = database
        self.timeout_s = timeout_s
        self._conn: sqlite3.Connection | None = None
        self._pid = 0
        self._lock = threading.Lock()

    def version(self) -> int:
        with self._lock:
            if self._conn is None or self._pid != os.getpid():
                self._conn = sqlite3.connect(self.database, timeout=self.timeout_s, check_same_thread=False)
                self._pid = os.getpid()
            return int(self._conn.execute("PRAGMA data_version").fetchone()[0])

    def close(self) -> None:
        with self._lock:
            if self._conn is not None and self._pid == os.getpid():
                self._conn.close()
            self._conn = None
