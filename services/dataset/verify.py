"""Checks the files on disk against the index: digests, sizes, row counts, missing files, orphans; sweeps
temporary files that a crashed writer left behind."""

from __future__ import annotations

import time
from collections import defaultdict
from pathlib import Path

from sqlalchemy import select

from schemas.records import FileRecord, PlanRecord, Problem, VerifyReport
from services.dataset.arrow import trajectory_sha256
from services.dataset.errors import DatasetError
from services.dataset.fsutil import sha256_file
from services.dataset.index import SqlIndex
from services.dataset.layout import TMP_SUFFIX, TRAJECTORY_DIR, TRAJECTORY_SUFFIX, relative, resolve
from services.dataset.parquet_reader import TrajectoryFile
from services.dataset.tables import table_of

SWEEP_AFTER_S = 60.0
"""Temporary files younger than this may belong to a live writer and are left alone."""


def sweep_tmp(root: Path, older_than_s: float = SWEEP_AFTER_S) -> list[str]:
    """Remove ``*.tmp`` files under the data root older than ``older_than_s``; their paths."""
    now = time.time()
    swept: list[str] = []
    for p in sorted(root.rglob(f"*{TMP_SUFFIX}")):
        try:
            if p.is_file() and now - p.stat().st_mtime >= older_than_s:
                p.unlink()
                swept.append(relative(root, p))
        except FileNotFoundError:  # its writer renamed or removed it meanwhile
            continue
    return swept


def verify(index: SqlIndex, root: Path, sweep_after_s: float = SWEEP_AFTER_S, deep: bool = False) -> VerifyReport:
    """Recompute every indexed file's sha256, size and rows, check each plan's row group, list orphans.

    ``deep`` also reads every trajectory and compares its digest with ``plans.sha256``.
    """
    report = VerifyReport(swept=sweep_tmp(root, sweep_after_s))
    records = index.fetch(FileRecord, select(table_of(FileRecord)))
    p = table_of(PlanRecord).c
    by_file: dict[str, list[tuple[str, int, str, int | None]]] = defaultdict(list)
    for plan_id, file, row_group, digest, makespan in index.rows(
        select(p.plan_id, p.file, p.row_group, p.sha256, p.makespan).where(p.file.is_not(None))
    ):
        by_file[file].append((plan_id, row_group, digest, makespan))
    for rec in records:
        report.files_checked += 1
        plans = by_file.get(rec.file, [])
        report.plans_checked += len(plans)
        report.problems.extend(_check_file(root, rec, plans, deep))
    indexed = {rec.file for rec in records}
    for path in sorted((root / TRAJECTORY_DIR).rglob(f"*{TRAJECTORY_SUFFIX}")):
        rel = relative(root, path)
        if rel not in indexed:
            report.problems.append(Problem(kind="orphan", file=rel, detail="on disk but not in the index"))
    return report


def _check_file(
    root: Path, rec: FileRecord, plans: list[tuple[str, int, str, int | None]], deep: bool
) -> list[Problem]:
    try:
        path = resolve(root, rec.file)
    except DatasetError as exc:
        return [Problem(kind="unreadable", file=rec.file, detail=str(exc))]
    if not path.is_file():
        missing = [Problem(kind="missing_file", file=rec.file, detail="indexed file is not on disk")]
        return missing + [
            Problem(kind="missing_file", file=rec.file, plan_id=plan_id, detail="the plan's file is not on disk")
            for plan_id, *_ in plans
        ]
    problems: list[Problem] = []
    size = path.stat().st_size
    if size != rec.bytes:
        problems.append(Problem(kind="size_mismatch", file=rec.file, detail=f"{size} bytes; indexed {rec.bytes}"))
    digest = sha256_file(path)
    if digest != rec.sha256:
        problems.append(Problem(kind="hash_mismatch", file=rec.file, detail=f"sha256 {digest}; indexed {rec.sha256}"))
    try:
        tf = TrajectoryFile(path)
    except DatasetError as exc:
        return [*problems, Problem(kind="unreadable", file=rec.file, detail=str(exc))]
    if tf.num_rows != rec.rows:
        problems.append(Problem(kind="rows_mismatch", file=rec.file, detail=f"{tf.num_rows} rows; indexed {rec.rows}"))
    for plan_id, row_group, plan_digest, makespan in plans:
        problems.extend(_check_plan(tf, rec.file, plan_id, row_group, plan_digest, makespan, deep))
    return problems


def _check_plan(
    tf: TrajectoryFile, file: str, plan_id: str, row_group: int, digest: str, makespan: int | None, deep: bool
) -> list[Problem]:
    meta = tf.plans.get(plan_id)
    if meta is None or meta.row_group != row_group or row_group >= tf.num_row_groups:
        where = "absent" if meta is None else f"in row group {meta.row_group}"
        detail = f"indexed in row group {row_group}; footer: {where}"
        return [Problem(kind="bad_row_group", file=file, plan_id=plan_id, detail=detail)]
    rows = tf.row_group_rows(row_group)
    if makespan is not None and rows != makespan + 1:
        detail = f"row group has {rows} steps; makespan {makespan} needs {makespan + 1}"
        return [Problem(kind="rows_mismatch", file=file, plan_id=plan_id, detail=detail)]
    if deep:
        try:
            actual = trajectory_sha256(tf.trajectory(plan_id, row_group))
        except DatasetError as exc:
            return [Problem(kind="unreadable", file=file, plan_id=plan_id, detail=str(exc))]
        if actual != digest:
            detail = f"trajectory sha256 {actual}; indexed {digest}"
            return [Problem(kind="trajectory_mismatch", file=file, plan_id=plan_id, detail=detail)]
    return []
