"""Reads trajectory files: the footer's plan table and one plan's row group."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from schemas.plan import Plan
from schemas.trajectory import Trajectory
from services.dataset.arrow import TRAJECTORY_SCHEMA, table_trajectory
from services.dataset.errors import CorruptDataError
from services.dataset.layout import PARQUET_META_KEY, check_version


@dataclass(frozen=True)
class FilePlanMeta:
    """What the footer says about one plan of the file."""

    plan_id: str
    row_group: int
    steps: int
    robot_ids: list[str]
    object_ids: list[str]
    plan: dict[str, Any] | None


class TrajectoryFile:
    """An open trajectory file: its footer metadata, checked against the layout version and schema."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self.parquet = pq.ParquetFile(path)
        except (OSError, pa.ArrowInvalid) as exc:
            raise CorruptDataError(f"{path} is not a readable Parquet file: {exc}") from None
        meta = self.parquet.schema_arrow.metadata or {}
        if PARQUET_META_KEY not in meta:
            raise CorruptDataError(f"{path} has no {PARQUET_META_KEY.decode()!r} footer metadata")
        doc = json.loads(meta[PARQUET_META_KEY])
        check_version(doc.get("layout_version"), f"trajectory file {path}")
        if not self.parquet.schema_arrow.remove_metadata().equals(TRAJECTORY_SCHEMA.remove_metadata()):
            raise CorruptDataError(f"{path} does not have the trajectory schema")
        self.plans = {p["plan_id"]: FilePlanMeta(**p) for p in doc["plans"]}

    @property
    def num_rows(self) -> int:
        return int(self.parquet.metadata.num_rows)

    @property
    def num_row_groups(self) -> int:
        return int(self.parquet.num_row_groups)

    def row_group_rows(self, i: int) -> int:
        return int(self.parquet.metadata.row_group(i).num_rows)

    def meta(self, plan_id: str) -> FilePlanMeta:
        try:
            return self.plans[plan_id]
        except KeyError:
            raise CorruptDataError(f"{self.path} holds no plan {plan_id}") from None

    def trajectory(self, plan_id: str, row_group: int) -> Trajectory:
        """The trajectory of ``plan_id``, read from row group ``row_group`` only."""
        meta = self.meta(plan_id)
        if meta.row_group != row_group or not 0 <= row_group < self.num_row_groups:
            raise CorruptDataError(f"{self.path}: plan {plan_id} is in row group {meta.row_group}, not {row_group}")
        table = self.parquet.read_row_group(row_group)
        ids = table.column("plan_id").unique().to_pylist()
        if ids != [plan_id]:
            raise CorruptDataError(f"{self.path}: row group {row_group} holds plans {ids}, expected {plan_id}")
        return table_trajectory(table, meta.robot_ids, meta.object_ids)

    def plan(self, plan_id: str) -> Plan | None:
        raw = self.meta(plan_id).plan
        return None if raw is None else Plan.model_validate(raw)
