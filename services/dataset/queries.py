"""Plan listings with filters and paging, and the statistics of the index."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np
from sqlalchemy import ColumnElement, Select, func, select

from schemas.records import (
    ConfigurationRecord,
    DatasetStats,
    Distribution,
    FamilyStats,
    FileRecord,
    PlanFilter,
    PlanRecord,
)
from services.dataset.errors import StoreInputError
from services.dataset.index import SqlIndex
from services.dataset.tables import table_of

MAX_PAGE = 1000
HISTOGRAM_BINS = 20
QUANTILES = {"p05": 5, "p25": 25, "p50": 50, "p75": 75, "p95": 95}

plans = table_of(PlanRecord)
configurations = table_of(ConfigurationRecord)
files = table_of(FileRecord)


def plan_conditions(f: PlanFilter) -> list[ColumnElement[bool]]:
    c = plans.c
    conds: list[ColumnElement[bool]] = []
    for name in ("family", "n_robots", "n_objects", "status", "parent_plan_id", "configuration_id"):
        value = getattr(f, name)
        if value is not None:
            conds.append(c[name] == value)
    if f.makespan_min is not None:
        conds.append(c.makespan >= f.makespan_min)
    if f.makespan_max is not None:
        conds.append(c.makespan <= f.makespan_max)
    if f.replans is not None:
        conds.append(c.parent_plan_id.is_not(None) if f.replans else c.parent_plan_id.is_(None))
    return conds


def list_plans(index: SqlIndex, f: PlanFilter | None = None, limit: int = 100, offset: int = 0) -> list[PlanRecord]:
    """Plans matching ``f`` in a stable order (creation time, then id), one page."""
    if not 1 <= limit <= MAX_PAGE or offset < 0:
        raise StoreInputError(f"limit must be in [1, {MAX_PAGE}] and offset at least 0; got {limit}, {offset}")
    stmt: Select[Any] = select(plans).where(*plan_conditions(f or PlanFilter()))
    stmt = stmt.order_by(plans.c.created, plans.c.plan_id).limit(limit).offset(offset)
    return index.fetch(PlanRecord, stmt)


def count_plans(index: SqlIndex, f: PlanFilter | None = None) -> int:
    stmt = select(func.count()).select_from(plans).where(*plan_conditions(f or PlanFilter()))
    return int(index.scalar(stmt))


def distribution(values: list[int] | np.ndarray, bins: int = HISTOGRAM_BINS) -> Distribution:
    """Count, moments, quantiles and a histogram of ``values``."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return Distribution()
    counts, edges = np.histogram(x, bins=bins)
    return Distribution(
        count=int(x.size),
        min=float(x.min()),
        max=float(x.max()),
        mean=float(x.mean()),
        std=float(x.std()),
        quantiles={k: float(np.percentile(x, q)) for k, q in QUANTILES.items()},
        edges=[float(e) for e in edges],
        counts=[int(n) for n in counts],
    )


def stats(index: SqlIndex) -> DatasetStats:
    """Counts per family and status; makespan distributions of originals, re-plans and full re-plans."""
    c = plans.c
    by_family_status = index.rows(select(c.family, c.status, func.count()).group_by(c.family, c.status))
    configs = index.rows(
        select(configurations.c.family, configurations.c.feasible, func.count()).group_by(
            configurations.c.family, configurations.c.feasible
        )
    )
    successes = index.rows(
        select(c.family, c.parent_plan_id.is_not(None), c.makespan, c.full_makespan).where(c.status == "success")
    )
    families: dict[str, FamilyStats] = defaultdict(FamilyStats)
    total_status: dict[str, int] = defaultdict(int)
    for family, status, n in by_family_status:
        fam = families[family]
        fam.by_status[status] = int(n)
        fam.plans += int(n)
        total_status[status] += int(n)
    infeasible = 0
    for family, feasible, n in configs:
        families[family].configurations += int(n)
        infeasible += 0 if feasible else int(n)
    samples: dict[tuple[str, str], list[int]] = defaultdict(list)
    for family, is_replan, makespan, full in successes:
        if is_replan:
            samples[(family, "replans")].append(makespan)
            if full is not None:
                samples[(family, "full")].append(full)
        else:
            samples[(family, "originals")].append(makespan)
    for (family, kind), values in samples.items():
        setattr(families[family], kind, distribution(values))
    return DatasetStats(
        configurations=sum(f.configurations for f in families.values()),
        infeasible_configurations=infeasible,
        plans=sum(total_status.values()),
        files=int(index.scalar(select(func.count()).select_from(files))),
        by_status=dict(total_status),
        families=dict(sorted(families.items())),
    )
