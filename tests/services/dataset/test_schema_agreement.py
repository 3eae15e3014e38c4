"""The records of schemas/records.py, the SQL tables, the migrated database and the Arrow schema agree."""

from __future__ import annotations

import types
from datetime import datetime
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import pyarrow as pa
import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import BigInteger, Boolean, DateTime, Double, Integer, String, Text, inspect

from schemas.records import INDEX_RECORDS, PlanRecord, Record, TrajectoryRow
from services.dataset import DatasetStore
from services.dataset.arrow import TRAJECTORY_SCHEMA, trajectory_table
from services.dataset.tables import TABLES, from_row, metadata, table_of, to_row
from tests.services.dataset import factory as f

SQL_TYPES: dict[type, tuple[type, ...]] = {
    str: (String, Text),
    int: (BigInteger, Integer),
    float: (Double,),
    bool: (Boolean,),
    datetime: (DateTime,),
}
ARROW_TYPES = {"plan_id": pa.string(), "step": pa.int32()}


def _optional(annotation: Any) -> bool:
    return get_origin(annotation) in (Union, types.UnionType) and type(None) in get_args(annotation)


def _python_type(annotation: Any) -> type:
    """The scalar type under Annotated / Optional / Literal."""
    while True:
        origin = get_origin(annotation)
        if origin is Annotated:
            annotation = get_args(annotation)[0]
        elif origin in (Union, types.UnionType):
            (annotation,) = [a for a in get_args(annotation) if a is not type(None)]
        elif origin is Literal:
            return type(get_args(annotation)[0])
        else:
            assert isinstance(annotation, type)
            return annotation


def _samples() -> dict[type[Record], Record]:
    from schemas.records import DatasetRecord, FileRecord, JobRecord, ModelRecord, SplitRecord

    cfg = f.config(f.scene(), parent="a" * 64, drop_step=3)
    plan = f.entry(cfg).record.model_copy(update={"file": "trajectories/x.parquet", "row_group": 0, "sha256": "b" * 64})
    return {
        type(cfg): cfg,
        PlanRecord: plan,
        FileRecord: FileRecord(file="trajectories/x.parquet", sha256="c" * 64, bytes=10, rows=2),
        JobRecord: JobRecord(job_id="j1", kind="generate", error="boom"),
        ModelRecord: ModelRecord(version="v1", scope="husky", weights_sha256="d" * 64, weights_file="m/v1.pt"),
        DatasetRecord: DatasetRecord(dataset_id="d1", name="husky-all"),
        SplitRecord: SplitRecord(dataset_id="d1", configuration_id="e" * 64, split="train"),
    }


@pytest.mark.parametrize("record", INDEX_RECORDS, ids=lambda r: r.table)
def test_each_table_has_the_records_fields_types_and_nullability(record: type[Record]) -> None:
    table = table_of(record)
    assert [c.name for c in table.columns] == list(record.model_fields)
    sample = _samples()[record]
    for name, info in record.model_fields.items():
        column = table.c[name]
        assert column.nullable == _optional(info.annotation), name
        assert isinstance(column.type, SQL_TYPES[_python_type(info.annotation)]), (name, column.type)
    assert from_row(record, to_row(sample)) == sample


def test_the_arrow_schema_has_the_trajectory_rows_fields() -> None:
    assert TRAJECTORY_SCHEMA.names == list(TrajectoryRow.model_fields)
    for field in TRAJECTORY_SCHEMA:
        assert not field.nullable
        if field.name in ARROW_TYPES:
            assert field.type == ARROW_TYPES[field.name]
        else:
            assert pa.types.is_list(field.type) and not field.type.value_field.nullable
    assert TRAJECTORY_SCHEMA.field("held").type.value_type == pa.int32()
    assert TRAJECTORY_SCHEMA.field("q").type.value_type == pa.float64()
    # the Parquet plan_id joins the index's plans.plan_id
    plan_id_type = table_of(PlanRecord).c.plan_id.type
    assert isinstance(plan_id_type, String) and plan_id_type.length == 64


def test_written_rows_validate_as_trajectory_rows() -> None:
    cfg = f.config(f.scene())
    e = f.entry(cfg, makespan=3)
    assert e.trajectory is not None
    rows = trajectory_table(e.record.plan_id, e.trajectory).to_pylist()
    parsed = [TrajectoryRow.model_validate(r) for r in rows]
    assert [r.step for r in parsed] == [0, 1, 2, 3] and len(parsed[0].q) == 12 and len(parsed[0].held) == 2


def test_the_migrated_database_matches_the_tables(store: DatasetStore) -> None:
    with store.index.engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn, opts={"compare_type": True}), metadata)
        inspector = inspect(conn)
        for record, table in TABLES.items():
            stored = {c["name"]: c["nullable"] for c in inspector.get_columns(record.table)}
            assert stored == {c.name: c.nullable for c in table.columns}, record.table
    assert diff == []
