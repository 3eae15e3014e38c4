"""The SQL index: schema upgrade, idempotent inserts (duplicates ignored) and reads by key."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TypeVar

from sqlalchemy import Engine, Select, select
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.engine import Connection

from schemas.records import Record
from services.dataset import migrate
from services.dataset.db import CommitWatch, make_engine, writer
from services.dataset.errors import DatasetError
from services.dataset.tables import from_row, table_of, to_row

R = TypeVar("R", bound=Record)
IN_CHUNK = 500
"""Keys per ``IN (…)`` list (SQLite limits bound parameters per statement)."""
BACKENDS = ("sqlite", "postgresql")


class SqlIndex:
    """The tables of ``services.dataset.tables`` on one engine (SQLite or PostgreSQL)."""

    def __init__(self, engine: Engine) -> None:
        if engine.dialect.name not in BACKENDS:
            raise DatasetError(f"index backend {engine.dialect.name!r} is not supported; use one of {BACKENDS}")
        self.engine = engine
        self._writer = writer(engine)
        database = engine.url.database
        on_file = engine.dialect.name == "sqlite" and bool(database) and database != ":memory:"
        self._commits = CommitWatch(str(database)) if on_file else None

    @classmethod
    def from_url(cls, url: str) -> SqlIndex:
        return cls(make_engine(url))

    def upgrade(self) -> None:
        """``alembic upgrade head`` on this index."""
        migrate.upgrade(self.engine)

    def dispose(self) -> None:
        if self._commits is not None:
            self._commits.close()
        self.engine.dispose()

    def change_stamp(self) -> int | None:
        """A number that changes whenever a transaction commits to the index, for caches of what it holds.

        On a SQLite file: its :class:`~services.dataset.db.CommitWatch` (microseconds against a query's
        fraction of a millisecond). None where there is no such probe (PostgreSQL, an in-memory SQLite
        database): a cache must then ask the index itself.
        """
        return None if self._commits is None else self._commits.version()

    @contextmanager
    def transaction(self) -> Iterator[Connection]:
        """One write transaction (on SQLite it holds the write lock from ``BEGIN``)."""
        with self._writer.begin() as conn:
            yield conn

    @staticmethod
    def insert_ignore(conn: Connection, records: Sequence[Record]) -> None:
        """Insert records of one type; rows whose key is already stored are left as they are."""
        if not records:
            return
        kinds = {type(r) for r in records}
        if len(kinds) != 1:
            raise TypeError(f"insert_ignore takes records of one type, got {sorted(k.__name__ for k in kinds)}")
        table = table_of(kinds.pop())
        dialect_insert = postgresql.insert if conn.dialect.name == "postgresql" else sqlite.insert
        conn.execute(dialect_insert(table).on_conflict_do_nothing(), [to_row(r) for r in records])

    def existing(self, record: type[Record], keys: Iterable[str]) -> set[str]:
        """Those of ``keys`` (values of the record's single-column primary key) already stored."""
        table = table_of(record)
        (pk,) = table.primary_key.columns
        wanted = list(dict.fromkeys(keys))
        found: set[str] = set()
        with self.engine.connect() as conn:
            for i in range(0, len(wanted), IN_CHUNK):
                chunk = wanted[i : i + IN_CHUNK]
                found.update(conn.execute(select(pk).where(pk.in_(chunk))).scalars())
        return found

    def get(self, record: type[R], *key: Any) -> R | None:
        """The stored record with primary key ``key``, or None."""
        table = table_of(record)
        cols = list(table.primary_key.columns)
        if len(key) != len(cols):
            raise TypeError(f"{record.table} has a key of {len(cols)} columns, got {len(key)} values")
        stmt = select(table).where(*(c == k for c, k in zip(cols, key, strict=True)))
        rows = self.fetch(record, stmt)
        return rows[0] if rows else None

    def fetch(self, record: type[R], stmt: Select[Any]) -> list[R]:
        """Records from a select over the record's table."""
        with self.engine.connect() as conn:
            return [from_row(record, dict(row)) for row in conn.execute(stmt).mappings()]

    def scalar(self, stmt: Select[Any]) -> Any:
        with self.engine.connect() as conn:
            return conn.execute(stmt).scalar()

    def rows(self, stmt: Select[Any]) -> list[Any]:
        with self.engine.connect() as conn:
            return list(conn.execute(stmt).all())
