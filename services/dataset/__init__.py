"""The dataset store: trajectories in Parquet files, an SQL index (SQLite or PostgreSQL), verify, export."""

from services.dataset.errors import (
    CorruptDataError,
    DatasetError,
    LayoutVersionError,
    NotFoundError,
    StoreInputError,
)
from services.dataset.store import DatasetStore, PlanEntry, open_store

__all__ = [
    "CorruptDataError",
    "DatasetError",
    "DatasetStore",
    "LayoutVersionError",
    "NotFoundError",
    "PlanEntry",
    "StoreInputError",
    "open_store",
]
