"""Crash safety of writes: a writer killed at any moment leaves nothing indexed that is not on disk, and
running the same work again completes it without duplicates."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from sqlalchemy import func, select

from retamp.settings import Settings
from schemas.records import FileRecord, PlanRecord
from services.dataset import DatasetStore
from services.dataset import parquet_writer as writer_module
from services.dataset.tables import table_of
from tests.services.dataset import factory as f

REPO = Path(__file__).resolve().parents[3]
UNITS = 12
WRITER = f"""
import sys
import pyarrow as pa
from retamp.settings import Settings
from services.dataset import DatasetStore
from tests.services.dataset import factory as f

with DatasetStore(Settings(data=sys.argv[1], database_url=None)) as store:
    pa.array(["warm up"])  # pyarrow's lazy imports happen here, not inside the timed window
    print("ready", flush=True)
    for k in range({UNITS}):
        cfg = f.config(f.scene("husky", 2, 2, shift=0.001 * k))
        store.write_unit([cfg], [f.entry(cfg, 0, 150), f.entry(cfg, 1, 200), f.entry(cfg, 0, status="failed", seed=1)])
"""


def _counts(store: DatasetStore) -> tuple[int, int]:
    def n(record: type) -> int:
        return int(store.index.scalar(select(func.count()).select_from(table_of(record))))

    return n(PlanRecord), n(FileRecord)


def test_a_failed_rename_indexes_nothing_and_leaves_no_file(
    store: DatasetStore, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = f.config(f.scene())
    entries = [f.entry(cfg, 0), f.entry(cfg, 1)]

    def crash(tmp: Path, final: Path) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(writer_module, "publish", crash)
    with pytest.raises(OSError, match="disk full"):
        store.write_unit([cfg], entries)
    assert _counts(store) == (0, 0)
    assert not [p for p in store.root.rglob("*") if p.is_file() and p.suffix in (".parquet", ".tmp")]
    monkeypatch.undo()
    assert store.write_unit([cfg], entries) is not None
    assert _counts(store) == (2, 1)


def test_a_writer_killed_at_random_moments_resumes_without_duplicates(tmp_path: Path) -> None:
    data = tmp_path / "data"
    rng = random.Random(7)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    for _ in range(3):
        proc = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(data)], stdout=subprocess.PIPE, text=True, cwd=REPO, env=env
        )
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        try:
            proc.wait(timeout=rng.uniform(0.0, 0.35))
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
        with DatasetStore(Settings(data=data, database_url=None)) as store:
            report = store.verify(sweep_after_s=0)
            # a kill between the rename and the index commit leaves at most one unindexed file
            assert [p.kind for p in report.problems] in ([], ["orphan"]), report.problems
    done = subprocess.run([sys.executable, "-c", WRITER, str(data)], cwd=REPO, env=env, capture_output=True, timeout=60)
    assert done.returncode == 0, done.stderr
    with DatasetStore(Settings(data=data, database_url=None)) as store:
        assert _counts(store) == (3 * UNITS, UNITS)
        report = store.verify(sweep_after_s=0, deep=True)
        assert report.ok, report.problems
