"""Writing units of work and reading them back: round trip, idempotency, refusals."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import func, select

from retamp.settings import Settings
from schemas.records import ConfigurationRecord, FileRecord, PlanRecord
from services.dataset import (
    DatasetStore,
    LayoutVersionError,
    NotFoundError,
    PlanEntry,
    StoreInputError,
)
from services.dataset.layout import LAYOUT_FILE, TRAJECTORY_DIR, resolve, unit_file
from services.dataset.parquet_writer import FilePlan, write_file
from services.dataset.tables import table_of
from tests.services.dataset import factory as f


def _unit() -> tuple[ConfigurationRecord, list[PlanEntry]]:
    cfg = f.config(f.scene())
    return cfg, [f.entry(cfg, 0, makespan=12), f.entry(cfg, 1, makespan=20), f.entry(cfg, 0, status="failed", seed=1)]


def _count(store: DatasetStore, record: type) -> int:
    return int(store.index.scalar(select(func.count()).select_from(table_of(record))))


def _files_on_disk(store: DatasetStore) -> list[Path]:
    return sorted((store.root / TRAJECTORY_DIR).rglob("*"))


def test_round_trip_of_a_file_and_its_index_rows(store: DatasetStore) -> None:
    cfg, entries = _unit()
    record = store.write_unit([cfg], entries)
    assert record is not None and record.rows == 13 + 21
    path = resolve(store.root, record.file)
    assert path.is_file() and path.stat().st_size == record.bytes
    assert store.get_file(record.file) == record
    for i, e in enumerate(entries[:2]):
        stored = store.get_plan(e.record.plan_id)
        assert (stored.file, stored.row_group) == (record.file, i)
        assert stored.model_dump(exclude={"file", "row_group", "sha256"}) == e.record.model_dump(
            exclude={"file", "row_group", "sha256"}
        )
        traj = store.read_trajectory(e.record.plan_id)
        assert e.trajectory is not None
        for name in ("q", "ee", "objects", "held"):
            assert np.array_equal(getattr(traj, name), getattr(e.trajectory, name))
        assert traj.robot_ids == e.trajectory.robot_ids and traj.object_ids == e.trajectory.object_ids
        assert store.read_plan(e.record.plan_id) == e.plan
    failed = store.get_plan(entries[2].record.plan_id)
    assert failed.status == "failed" and failed.file is None
    with pytest.raises(NotFoundError):
        store.read_trajectory(failed.plan_id)
    assert store.get_configuration(cfg.configuration_id).scene_config() == f.scene()


def test_the_same_unit_twice_gives_one_row_and_one_file(store: DatasetStore) -> None:
    cfg, entries = _unit()
    first = store.write_unit([cfg], entries)
    assert store.write_unit([cfg], entries) is None
    assert _count(store, PlanRecord) == 3 and _count(store, ConfigurationRecord) == 1
    assert _count(store, FileRecord) == 1
    assert [p for p in _files_on_disk(store) if p.is_file()] == [resolve(store.root, first.file)]  # type: ignore[union-attr]


def test_a_file_renamed_but_never_indexed_is_rewritten_and_indexed_on_rerun(store: DatasetStore) -> None:
    cfg, entries = _unit()
    # the crash: the file is durable under its final name, the index transaction never ran
    traced = [e for e in entries if e.trajectory is not None]
    rel = unit_file(["random"], [e.record.plan_id for e in traced])
    write_file(store.root, rel, [FilePlan(e.record.plan_id, e.trajectory, e.plan) for e in traced])  # type: ignore[arg-type]
    assert [p.kind for p in store.verify().problems] == ["orphan"]
    record = store.write_unit([cfg], entries)
    assert record is not None and record.file == rel
    assert store.verify(sweep_after_s=0).ok
    assert _count(store, FileRecord) == 1


def test_re_plans_refer_to_their_parent(store: DatasetStore) -> None:
    cfg, entries = _unit()
    store.write_unit([cfg], entries)
    parent = entries[0].record
    g1 = f.config(f.scene(shift=0.05), parent=parent.plan_id, drop_step=4)
    replan = f.entry(g1, 1, makespan=9)
    assert replan.record.full_makespan == 13
    store.write_unit([g1], [replan])
    stored = store.get_plan(replan.record.plan_id)
    assert (stored.parent_plan_id, stored.drop_step, stored.full_makespan) == (parent.plan_id, 4, 13)


def test_a_unit_that_refers_to_unknown_rows_is_refused_before_any_file_is_written(store: DatasetStore) -> None:
    _, entries = _unit()
    with pytest.raises(StoreInputError, match="configurations neither in the unit nor stored"):
        store.write_unit([], entries)
    orphan = f.config(f.scene(shift=0.05), parent="f" * 64, drop_step=3)
    with pytest.raises(StoreInputError, match="parent plans neither in the unit nor stored"):
        store.write_unit([orphan], [f.entry(orphan)])
    assert not [p for p in _files_on_disk(store) if p.is_file()]
    assert _count(store, PlanRecord) == 0


def test_inconsistent_plans_are_refused(store: DatasetStore) -> None:
    cfg, entries = _unit()
    wrong = PlanEntry(entries[0].record.model_copy(update={"makespan": 99}), entries[0].trajectory)
    with pytest.raises(StoreInputError, match="makespan 99"):
        store.write_unit([cfg], [wrong])
    with pytest.raises(StoreInputError, match="same plan twice"):
        store.write_unit([cfg], [entries[0], entries[0]])
    bad = entries[0].trajectory
    assert bad is not None
    bad.q[0, 0, 0] = np.nan
    with pytest.raises(StoreInputError, match="NaN"):
        store.write_unit([cfg], [entries[0]])


def test_unknown_ids_raise_not_found(store: DatasetStore) -> None:
    with pytest.raises(NotFoundError, match="no plan"):
        store.get_plan("0" * 64)
    with pytest.raises(NotFoundError, match="no configuration"):
        store.get_configuration("0" * 64)


def test_a_data_folder_of_another_layout_version_is_refused(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    (data / LAYOUT_FILE).write_text(json.dumps({"layout_version": 2}))
    with pytest.raises(LayoutVersionError, match="layout version 2; this retamp reads layout version 1"):
        DatasetStore(Settings(data=data, database_url=None)).open()


def test_jobs_are_created_once_updated_and_listed(store: DatasetStore) -> None:
    job = store.create_job("generate", {"family": "husky", "configs": 2}, total=4)
    assert store.create_job("generate", {"configs": 2, "family": "husky"}).job_id == job.job_id
    assert job.state == "queued" and job.total == 4
    running = store.update_job(job.job_id, state="running", done=1)
    assert (running.state, running.done, running.total) == ("running", 1, 4)
    assert running.updated >= job.updated
    other = store.create_job("train", {"scope": "unified"}, job_id="train-1")
    assert [j.job_id for j in store.list_jobs(state="running")] == [job.job_id]
    assert {j.job_id for j in store.list_jobs()} == {job.job_id, other.job_id}
    assert [j.job_id for j in store.list_jobs(kind="train")] == ["train-1"]
    with pytest.raises(StoreInputError, match="allowed: queued, running"):
        store.update_job(job.job_id, state="paused")
    with pytest.raises(NotFoundError):
        store.update_job("nope", state="done")
    with pytest.raises(NotFoundError):
        store.get_job("nope")


def test_sqlite_index_is_durable_and_checks_foreign_keys(tmp_path: Path) -> None:
    with DatasetStore(Settings(data=tmp_path, database_url=None)) as store, store.index.engine.connect() as conn:
        pragmas = {p: conn.exec_driver_sql(f"PRAGMA {p}").scalar() for p in ("journal_mode", "synchronous")}
        fk = conn.exec_driver_sql("PRAGMA foreign_keys").scalar()
    assert pragmas == {"journal_mode": "wal", "synchronous": 2}  # 2 = FULL
    assert fk == 1


def test_two_writers_racing_on_one_unit_leave_one_row_and_one_file(store: DatasetStore) -> None:
    cfg, entries = _unit()
    barrier = threading.Barrier(2)
    errors: list[BaseException] = []

    def write() -> None:
        try:
            with DatasetStore(store.settings) as other:
                barrier.wait()
                other.write_unit([cfg], entries)
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=write) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert (_count(store, PlanRecord), _count(store, FileRecord)) == (3, 1)
    assert len([p for p in _files_on_disk(store) if p.is_file()]) == 1
    assert store.verify(sweep_after_s=0, deep=True).ok


def test_an_infeasible_configuration_is_stored_without_plans(store: DatasetStore) -> None:
    cfg, entries = _unit()
    store.write_unit([cfg], entries)
    g1 = ConfigurationRecord.from_scene(
        f.scene(shift=0.3), parent_plan_id=entries[0].record.plan_id, drop_step=6,
        infeasible_reason="b0 rests out of reach of every robot",
    )
    assert store.write_unit([g1], []) is None
    assert not store.get_configuration(g1.configuration_id).feasible
    assert store.stats().infeasible_configurations == 1


def test_the_change_stamp_moves_with_every_commit_and_only_then(store: DatasetStore) -> None:
    stamp = store.index.change_stamp()
    if store.index.engine.dialect.name != "sqlite":
        assert stamp is None  # no cheap probe: caches ask the index itself
        return
    assert stamp is not None and store.index.change_stamp() == stamp
    _count(store, ConfigurationRecord)  # a read commits nothing
    assert store.index.change_stamp() == stamp
    cfg, entries = _unit()
    store.write_unit([cfg], entries)
    moved = store.index.change_stamp()
    assert moved != stamp
    plans = _count(store, PlanRecord)
    with DatasetStore(store.settings) as other:  # another engine on the same file, as another process has
        other.write_unit([cfg], [f.entry(cfg, 5, makespan=30, seed=3)])
    assert _count(store, PlanRecord) == plans + 1
    assert store.index.change_stamp() not in (stamp, moved)
