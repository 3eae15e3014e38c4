"""The embedded broker: kombu's SQLAlchemy transport on a SQLite file in the data folder; no server.

kombu 5.7 takes SQLite's write lock (``BEGIN IMMEDIATE``) before it marks a message delivered, so two
worker processes never receive the same message. This transport gives SQLite a 30 s busy timeout and keeps
the file in WAL mode without an fsync per message.

Polling is cheap, so it can be frequent: a queue found empty is queried again only once SQLite's
``PRAGMA data_version`` says another connection has committed to the file since (a message sent, one
restored), or :data:`FULL_POLL_S` has passed. Between those, a poll costs one pragma on a connection of its
own rather than two ORM queries inside a write lock, and a worker polls every :data:`POLLING_INTERVAL_S`.
"""

from __future__ import annotations

import time
from pathlib import Path
from queue import Empty
from typing import Any

from kombu.transport import TRANSPORT_ALIASES
from kombu.transport import sqlalchemy as sqla
from sqlalchemy import create_engine, event
from sqlalchemy.engine import make_url

from retamp.settings import Settings
from services.dataset.db import CommitWatch

SCHEME = "retamp-sqlite"
BROKER_FILE = "broker.sqlite"
POLLING_INTERVAL_S = 0.01
"""Sleep between polls that found nothing (kombu's default is 1 s; each unit of a job waits for a poll)."""
FULL_POLL_S = 1.0
"""Longest time a queue found empty goes without a real query, whatever ``data_version`` says."""
SQLITE_BUSY_TIMEOUT_S = 30.0


class EmbeddedChannel(sqla.Channel):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        database = make_url(self.connection.client.hostname).database
        self._watch = CommitWatch(database or ":memory:", SQLITE_BUSY_TIMEOUT_S)
        self._empty: dict[str, tuple[int, float]] = {}
        """Per queue: the data version and the time at which a real query last found it empty."""

    def _engine_from_config(self) -> Any:
        engine = create_engine(self.connection.client.hostname, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S})
        event.listen(engine, "connect", _pragmas)
        return engine

    def _get(self, queue: str, timeout: Any = None) -> Any:
        version = self._watch.version()  # read before the query: a commit after it changes it
        seen = self._empty.get(queue)
        if seen is not None and seen[0] == version and time.monotonic() - seen[1] < FULL_POLL_S:
            raise Empty()
        try:
            return super()._get(queue)
        except Empty:
            self._empty[queue] = (version, time.monotonic())
            raise

    def close(self) -> None:
        self._watch.close()
        super().close()


def _pragmas(dbapi_connection: Any, _record: Any) -> None:
    # WAL without an fsync per commit: a message lost to a power failure is recovered from the index, where
    # every job's state lives (retamp serve re-enqueues unfinished jobs at start-up).
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=NORMAL")
    finally:
        cursor.close()


class EmbeddedTransport(sqla.Transport):
    Channel = EmbeddedChannel
    polling_interval = POLLING_INTERVAL_S


TRANSPORT_ALIASES[SCHEME] = "workers.broker:EmbeddedTransport"


def broker_url(settings: Settings) -> str:
    """``settings.broker_url``, else the embedded broker's file under the data folder."""
    if settings.broker_url:
        return settings.broker_url
    path = (Path(settings.data) / BROKER_FILE).resolve()
    return f"{SCHEME}+sqlite:///{path}"


def is_embedded(url: str) -> bool:
    return url.startswith(f"{SCHEME}+")
