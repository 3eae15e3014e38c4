"""Writes one closed trajectory file per unit: ``*.tmp`` → write → fsync → rename → fsync the folder.

A file has one row per time step and one row group per plan. Its footer's ``retamp`` key holds JSON:
``{"layout_version", "plans": [{"plan_id", "row_group", "steps", "robot_ids", "object_ids", "plan"}]}``
(``plan``: the timed actions, :class:`schemas.plan.Plan` as JSON, or null).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq

from schemas.plan import Plan
from schemas.records import FileRecord
from schemas.trajectory import Trajectory
from services.dataset.arrow import TRAJECTORY_SCHEMA, check_trajectory, trajectory_sha256, trajectory_table
from services.dataset.fsutil import ensure_dir, publish, sha256_file, tmp_path
from services.dataset.layout import LAYOUT_VERSION, PARQUET_COMPRESSION, PARQUET_META_KEY, resolve


@dataclass(frozen=True)
class FilePlan:
    """One plan to write: its id, its trajectory and optionally its timed actions."""

    plan_id: str
    trajectory: Trajectory
    plan: Plan | None = None


@dataclass(frozen=True)
class WrittenPlan:
    plan_id: str
    row_group: int
    sha256: str


@dataclass(frozen=True)
class WrittenFile:
    """A closed, durable file and where each of its plans is."""

    record: FileRecord
    plans: list[WrittenPlan]


def footer_metadata(items: Sequence[FilePlan]) -> bytes:
    plans = [
        {
            "plan_id": it.plan_id,
            "row_group": i,
            "steps": it.trajectory.steps,
            "robot_ids": list(it.trajectory.robot_ids),
            "object_ids": list(it.trajectory.object_ids),
            "plan": None if it.plan is None else it.plan.model_dump(mode="json"),
        }
        for i, it in enumerate(items)
    ]
    return json.dumps({"layout_version": LAYOUT_VERSION, "plans": plans}, separators=(",", ":")).encode()


def write_file(root: Path, rel: str, items: Sequence[FilePlan]) -> WrittenFile:
    """Write ``items`` to ``root/rel`` durably and return its record (sha256, bytes, rows)."""
    for it in items:
        check_trajectory(it.trajectory)
    final = resolve(root, rel)
    ensure_dir(final.parent)
    tmp = tmp_path(final)
    schema = TRAJECTORY_SCHEMA.with_metadata({PARQUET_META_KEY: footer_metadata(items)})
    try:
        with open(tmp, "wb") as fh:
            with pq.ParquetWriter(fh, schema, compression=PARQUET_COMPRESSION) as writer:
                for it in items:
                    table = trajectory_table(it.plan_id, it.trajectory).replace_schema_metadata(schema.metadata)
                    writer.write_table(table, row_group_size=table.num_rows)
            fh.flush()
            os.fsync(fh.fileno())
        digest, size = sha256_file(tmp), tmp.stat().st_size
        publish(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)
    rows = sum(it.trajectory.steps for it in items)
    return WrittenFile(
        record=FileRecord(file=rel, sha256=digest, bytes=size, rows=rows),
        plans=[WrittenPlan(it.plan_id, i, trajectory_sha256(it.trajectory)) for i, it in enumerate(items)],
    )
