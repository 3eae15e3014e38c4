"""Export of a plan to the TAPAS / thesis layout (seven elements)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from services.dataset import DatasetStore, StoreInputError
from services.dataset.export import ELEMENTS
from services.scenes.tapas import import_tapas
from tests.services.dataset import factory as f


def test_export_writes_the_seven_elements(store: DatasetStore, tmp_path: Path) -> None:
    sc = f.scene("husky", 2, 2)
    cfg = f.config(sc)
    e = f.entry(cfg, 1, makespan=15)
    store.write_unit([cfg], [e])
    out = store.export_tapas(e.record.plan_id, tmp_path / "tapas")
    assert out == tmp_path / "tapas" / e.record.plan_id
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{name}.json" for name in ELEMENTS)
    doc = {name: json.loads((out / f"{name}.json").read_text()) for name in ELEMENTS}

    robots = doc["robot_file"]["robots"]
    assert [r["type"] for r in robots] == ["ur5_vacuum", "ur5_vacuum"]
    assert set(robots[0]) == {"name", "base_pos", "base_quat", "parent", "type", "home_pose", "start_pose", "vmax"}
    assert set(doc["obj_file"]["objects"][0]) == {
        "name", "shape", "start_pos", "start_quat", "goal_pos", "goal_quat", "parent"
    }
    back = import_tapas(doc["robot_file"], doc["obj_file"], family="husky")
    assert [r.base for r in back.robots] == [r.base for r in sc.robots]
    assert [(o.size, o.start, o.goal) for o in back.objects] == [(o.size, o.start, o.goal) for o in sc.objects]

    assert doc["metadata"]["plan_id"] == e.record.plan_id and doc["metadata"]["makespan"] == 15
    assert doc["metadata"]["row_group"] == 0 and doc["metadata"]["layout_version"] == 1
    assert doc["plan"]["makespan"] == 15
    assert doc["scene"]["family"] == "husky"
    assert doc["sequence"] == json.loads(e.record.sequence)
    traj = doc["trajectory"]
    assert e.trajectory is not None
    assert traj["steps"] == 16 and np.array_equal(np.array(traj["q"]), e.trajectory.q)
    assert np.array(traj["objects"]).shape == (16, 2, 7)
    assert traj["held"][6] == ["b0", None] and traj["held"][0] == [None, None]


def test_export_is_atomic_and_replaces_an_earlier_export(store: DatasetStore, tmp_path: Path) -> None:
    cfg = f.config(f.scene())
    e = f.entry(cfg, 0, makespan=5, with_plan=False)
    store.write_unit([cfg], [e])
    target = tmp_path / "out"
    first = store.export_tapas(e.record.plan_id, target)
    (first / "stale.json").write_text("{}")
    again = store.export_tapas(e.record.plan_id, target)
    assert again == first and not (again / "stale.json").exists()
    assert json.loads((again / "plan.json").read_text()) is None  # no timed actions were stored
    assert [p.name for p in target.iterdir()] == [e.record.plan_id]  # no temporary folders left


def test_a_plan_without_trajectory_is_not_exported(store: DatasetStore, tmp_path: Path) -> None:
    cfg = f.config(f.scene())
    e = f.entry(cfg, status="failed")
    store.write_unit([cfg], [e])
    with pytest.raises(StoreInputError, match="no trajectory"):
        store.export_tapas(e.record.plan_id, tmp_path)
