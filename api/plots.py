"""Makespan histograms of the dataset as PNG (``services.dataset.plots``), rendered on demand.

The plots are drawn from the successful plans of the index, all at once, and kept in memory until the
index holds another number of plans (plans are only ever added, so the count names the data drawn).
"""

from __future__ import annotations

import tempfile
import threading
from pathlib import Path

from sqlalchemy import func, select

from schemas.records import PlanFilter, PlanRecord
from services.dataset.store import DatasetStore
from services.dataset.tables import table_of

PAGE = 1000


def plan_count(store: DatasetStore) -> int:
    return int(store.index.scalar(select(func.count()).select_from(table_of(PlanRecord))))


def makespans(store: DatasetStore) -> dict[str, dict[str, list[int]]]:
    """family → makespans of successful originals, re-plans and full re-plans (steps)."""
    out: dict[str, dict[str, list[int]]] = {}
    offset = 0
    while rows := store.list_plans(PlanFilter(status="success"), limit=PAGE, offset=offset):
        for r in rows:
            if r.makespan is None:
                continue
            per = out.setdefault(r.family, {"original": [], "replan": [], "full": []})
            per["replan" if r.parent_plan_id else "original"].append(r.makespan)
            if r.parent_plan_id and r.full_makespan is not None:
                per["full"].append(r.full_makespan)
        offset += len(rows)
    return out


class PlotCache:
    """The PNGs by name (``makespan_<family>``, ``makespan_families``) for the index's current plan count."""

    def __init__(self) -> None:
        self._lock = threading.Lock()  # pyplot is not thread-safe, and one rendering serves all waiting
        self._plans = -1
        self._pngs: dict[str, bytes] = {}

    def get(self, store: DatasetStore) -> dict[str, bytes]:
        with self._lock:
            plans = plan_count(store)
            if plans != self._plans:
                self._pngs = render(makespans(store))
                self._plans = plans
            return self._pngs


def render(data: dict[str, dict[str, list[int]]]) -> dict[str, bytes]:
    from services.dataset.plots import makespan_histograms

    with tempfile.TemporaryDirectory(prefix="retamp-plots-") as tmp:
        return {path.stem: path.read_bytes() for path in makespan_histograms(data, Path(tmp))}
