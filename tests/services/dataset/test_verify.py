"""Crash safety: leftover temporary files are swept and never indexed; damaged or missing files are reported."""

from __future__ import annotations

import os
import shutil
import time

import pytest
from sqlalchemy import update

from schemas.records import FileRecord, PlanRecord
from services.dataset import CorruptDataError, DatasetStore
from services.dataset.layout import resolve
from services.dataset.tables import table_of
from services.dataset.verify import SWEEP_AFTER_S
from tests.services.dataset import factory as f


def _written(store: DatasetStore) -> FileRecord:
    cfg = f.config(f.scene())
    record = store.write_unit([cfg], [f.entry(cfg, 0), f.entry(cfg, 1, makespan=7)])
    assert record is not None
    return record


def test_a_clean_store_verifies(store: DatasetStore) -> None:
    _written(store)
    report = store.verify(deep=True)
    assert report.ok and report.files_checked == 1 and report.plans_checked == 2 and report.swept == []


def test_a_leftover_tmp_file_is_swept_and_never_indexed(store: DatasetStore) -> None:
    record = _written(store)
    final = resolve(store.root, record.file)
    leftover = final.with_name(final.name + ".4242.deadbeef.tmp")  # a writer killed mid-write
    leftover.write_bytes(b"PAR1 half a file")
    fresh = final.with_name("other.parquet.4243.cafecafe.tmp")
    fresh.write_bytes(b"PAR1 still being written")
    old = time.time() - 2 * SWEEP_AFTER_S
    os.utime(leftover, (old, old))
    report = store.verify()
    assert report.swept == [leftover.relative_to(store.root).as_posix()]
    assert not leftover.exists() and fresh.exists()  # a young temporary file may belong to a live writer
    assert report.ok
    assert store.index.get(FileRecord, leftover.relative_to(store.root).as_posix()) is None
    assert store.verify(sweep_after_s=0).swept == [fresh.relative_to(store.root).as_posix()]


def test_a_deleted_file_is_reported_with_its_plans(store: DatasetStore) -> None:
    record = _written(store)
    resolve(store.root, record.file).unlink()
    report = store.verify()
    assert {p.kind for p in report.problems} == {"missing_file"}
    assert sum(p.plan_id is not None for p in report.problems) == 2


def test_a_damaged_file_is_reported(store: DatasetStore) -> None:
    record = _written(store)
    path = resolve(store.root, record.file)
    data = bytearray(path.read_bytes())
    data[10] ^= 0xFF
    path.write_bytes(bytes(data))
    kinds = {p.kind for p in store.verify().problems}
    assert "hash_mismatch" in kinds


def test_a_truncated_file_is_unreadable(store: DatasetStore) -> None:
    record = _written(store)
    path = resolve(store.root, record.file)
    path.write_bytes(path.read_bytes()[: record.bytes // 2])
    kinds = {p.kind for p in store.verify().problems}
    assert {"size_mismatch", "hash_mismatch", "unreadable"} <= kinds


def test_an_unindexed_file_is_an_orphan(store: DatasetStore) -> None:
    record = _written(store)
    path = resolve(store.root, record.file)
    copy = path.with_name("0" * 64 + ".parquet")
    shutil.copy(path, copy)
    report = store.verify()
    assert [(p.kind, p.file) for p in report.problems] == [("orphan", copy.relative_to(store.root).as_posix())]


def test_deep_verify_and_reads_check_each_trajectory_against_its_digest(store: DatasetStore) -> None:
    _written(store)
    plan = store.list_plans()[0]
    plans = table_of(PlanRecord)
    with store.index.transaction() as conn:
        conn.execute(update(plans).where(plans.c.plan_id == plan.plan_id).values(sha256="0" * 64))
    assert store.verify().ok
    assert [(p.kind, p.plan_id) for p in store.verify(deep=True).problems] == [("trajectory_mismatch", plan.plan_id)]
    with pytest.raises(CorruptDataError, match="does not match its sha256"):
        store.read_trajectory(plan.plan_id)
