"""``/stats``: what the index holds, per family, with makespan distributions."""

from __future__ import annotations

from fastapi import APIRouter

from api.deps import StoreDep
from schemas.records import DatasetStats

router = APIRouter(tags=["dataset"])


@router.get("/stats", response_model=DatasetStats)
def stats(store: StoreDep) -> DatasetStats:
    return store.stats()
