"""Plan listings (filters, stable paging) and statistics."""

from __future__ import annotations

import pytest

from schemas.records import PlanFilter, PlanRecord
from services.dataset import DatasetStore, StoreInputError
from tests.services.dataset import factory as f


def _populate(store: DatasetStore) -> dict[str, list[PlanRecord]]:
    """husky 2×2: 3 originals (makespans 10, 20, 30) + 1 failed; 2 re-plans of the first (drop 5);
    shelf 2×3: 2 originals (40, 50); random 1×1: 1 original (60). Nine plans in four files."""
    out: dict[str, list[PlanRecord]] = {}
    husky = f.config(f.scene("husky", 2, 2))
    originals = [f.entry(husky, 0, 10), f.entry(husky, 1, 20), f.entry(husky, 0, 30, seed=7)]
    failed = f.entry(husky, 1, status="failed", seed=3)
    store.write_unit([husky], [*originals, failed])
    g1 = f.config(f.scene("husky", 2, 2, shift=0.1), parent=originals[0].record.plan_id, drop_step=5)
    replans = [f.entry(g1, 0, 8), f.entry(g1, 1, 12)]
    store.write_unit([g1], replans)
    shelf = f.config(f.scene("shelf", 2, 3))
    store.write_unit([shelf], [f.entry(shelf, 0, 40), f.entry(shelf, 1, 50)])
    single = f.config(f.scene("random", 1, 1))
    store.write_unit([single], [f.entry(single, 0, 60)])
    out["originals"] = [e.record for e in originals]
    out["replans"] = [e.record for e in replans]
    out["failed"] = [failed.record]
    return out


def _ids(plans: list[PlanRecord]) -> set[str]:
    return {p.plan_id for p in plans}


def test_filters_select_what_they_name(store: DatasetStore) -> None:
    rows = _populate(store)
    assert store.count_plans() == 9
    assert store.count_plans(PlanFilter(family="husky")) == 6
    assert store.count_plans(PlanFilter(family="shelf", n_objects=3)) == 2
    assert store.count_plans(PlanFilter(n_robots=1)) == 1
    assert _ids(store.list_plans(PlanFilter(status="failed"))) == _ids(rows["failed"])
    assert _ids(store.list_plans(PlanFilter(parent_plan_id=rows["originals"][0].plan_id))) == _ids(rows["replans"])
    assert _ids(store.list_plans(PlanFilter(replans=True))) == _ids(rows["replans"])
    assert store.count_plans(PlanFilter(replans=False)) == 7
    in_range = store.list_plans(PlanFilter(makespan_min=12, makespan_max=40))
    assert sorted(p.makespan for p in in_range if p.makespan is not None) == [12, 20, 30, 40]
    assert store.count_plans(PlanFilter(family="conveyor")) == 0


def test_paging_is_stable_and_covers_every_plan_once(store: DatasetStore) -> None:
    _populate(store)
    everything = store.list_plans(limit=1000)
    pages = [store.list_plans(limit=3, offset=o) for o in range(0, 9, 3)]
    assert [len(p) for p in pages] == [3, 3, 3]
    assert [p.plan_id for page in pages for p in page] == [p.plan_id for p in everything]
    assert store.list_plans(limit=3, offset=3) == pages[1]
    assert store.list_plans(limit=3, offset=9) == []
    with pytest.raises(StoreInputError, match="limit must be in"):
        store.list_plans(limit=0)
    with pytest.raises(StoreInputError, match="offset at least 0"):
        store.list_plans(offset=-1)


def test_stats_count_per_family_and_split_originals_from_replans(store: DatasetStore) -> None:
    _populate(store)
    stats = store.stats()
    assert (stats.configurations, stats.plans, stats.files) == (4, 9, 4)
    assert stats.by_status == {"success": 8, "failed": 1}
    husky = stats.families["husky"]
    assert (husky.configurations, husky.plans, husky.by_status) == (2, 6, {"success": 5, "failed": 1})
    assert (husky.originals.count, husky.originals.min, husky.originals.max) == (3, 10, 30)
    assert husky.originals.mean == pytest.approx(20.0)
    assert husky.originals.quantiles["p50"] == pytest.approx(20.0)
    assert (husky.replans.count, husky.replans.min, husky.replans.max) == (2, 8, 12)
    assert (husky.full.min, husky.full.max) == (13, 17)  # drop step 5 + re-plan makespan
    assert sum(husky.originals.counts) == 3 and len(husky.originals.edges) == len(husky.originals.counts) + 1
    assert stats.families["shelf"].replans.count == 0
    assert set(stats.families) == {"husky", "random", "shelf"}


def test_stats_of_an_empty_index(store: DatasetStore) -> None:
    stats = store.stats()
    assert (stats.configurations, stats.plans, stats.files, stats.families) == (0, 0, 0, {})
