"""The embedded broker: kombu's SQLAlchemy transport on a SQLite file in the data folder; no server.

kombu 5.7 takes SQLite's write lock (``BEGIN IMMEDIATE``) before it marks a message delivered, so two
worker processes never receive the same message. This transport polls every 0.05 s instead of kombu's
1 s (each unit of a job waits for one poll), gives SQLite a 30 s busy timeout, and keeps the file in WAL
mode without an fsync per message.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kombu.transport import TRANSPORT_ALIASES
from kombu.transport import sqlalchemy as sqla
from sqlalchemy import create_engine, event

from retamp.settings import Settings

SCHEME = "retamp-sqlite"
BROKER_FILE = "broker.sqlite"
POLLING_INTERVAL_S = 0.05
SQLITE_BUSY_TIMEOUT_S = 30.0


class EmbeddedChannel(sqla.Channel):
    def _engine_from_config(self) -> Any:
        engine = create_engine(self.connection.client.hostname, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S})
        event.listen(engine, "connect", _pragmas)
        return engine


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
