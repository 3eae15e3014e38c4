"""A drop gets the trajectory its worker planned from memory only when it is the one the index describes."""

from __future__ import annotations

from pathlib import Path

import pytest

from retamp.settings import Settings
from services.dataset.store import DatasetStore
from tests.services.dataset import factory
from workers.recent import RecentTrajectories


def test_a_trajectory_is_handed_out_once_and_only_when_its_digest_is_the_stored_one(tmp_path: Path) -> None:
    with DatasetStore(Settings(data=tmp_path)) as store:
        cfg = factory.config(factory.scene())
        entry = factory.entry(cfg)
        other = factory.entry(cfg, seed=1)  # another trajectory
        assert entry.trajectory is not None and other.trajectory is not None
        store.write_unit([cfg], [entry])
        stored = store.get_plan(entry.record.plan_id)
        recent = RecentTrajectories()
        recent.put(stored.plan_id, entry.trajectory)
        assert recent.get(stored) is entry.trajectory
        assert recent.get(stored) is None  # handed out once
        recent.put(stored.plan_id, other.trajectory)  # e.g. another worker stored the plan first
        assert recent.get(stored) is None
        recent.put(stored.plan_id, entry.trajectory)
        assert recent.get(entry.record) is None  # a record without a stored file has no digest


def test_the_oldest_trajectories_are_dropped_past_the_capacity(tmp_path: Path) -> None:
    with DatasetStore(Settings(data=tmp_path)) as store:
        cfg = factory.config(factory.scene())
        entry = factory.entry(cfg)
        assert entry.trajectory is not None
        store.write_unit([cfg], [entry])
        stored = store.get_plan(entry.record.plan_id)
        recent = RecentTrajectories(capacity=2)
        for plan_id in (stored.plan_id, "b", "c"):
            recent.put(plan_id, entry.trajectory)
        assert len(recent) == 2 and recent.get(stored) is None
        recent.put(stored.plan_id, entry.trajectory)
        assert recent.get(stored) is entry.trajectory
    with pytest.raises(ValueError, match="at least 1"):
        RecentTrajectories(capacity=0)
