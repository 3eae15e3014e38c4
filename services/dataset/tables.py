"""The SQL index's tables, derived field by field from the records in ``schemas/records.py``."""

from __future__ import annotations

from collections.abc import Mapping
from datetime import datetime
from typing import Any, TypeVar

from sqlalchemy import (
    BigInteger,
    Boolean,
    CheckConstraint,
    Column,
    DateTime,
    Double,
    ForeignKey,
    Integer,
    MetaData,
    String,
    Table,
    Text,
)
from sqlalchemy.types import TypeEngine

from schemas.records import INDEX_RECORDS, Record
from services.dataset.fields import FieldSpec, field_specs

NAMING_CONVENTION = {
    "ix": "ix_%(table_name)s_%(column_0_name)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}
metadata = MetaData(naming_convention=NAMING_CONVENTION)

R = TypeVar("R", bound=Record)


def column_type(spec: FieldSpec) -> TypeEngine[Any]:
    """The SQL type of a scalar field (lists are not stored in SQL)."""
    if spec.kind is str:
        if spec.json_text or spec.max_length is None:
            return Text()
        return String(spec.max_length)
    if spec.kind is bool:
        return Boolean()
    if spec.kind is int:
        return Integer() if spec.int32 else BigInteger()
    if spec.kind is float:
        return Double()
    if spec.kind is datetime:
        return DateTime(timezone=True)
    raise TypeError(f"field {spec.name!r} of kind {spec.kind.__name__} has no SQL column type")


def _column(spec: FieldSpec) -> Column[Any]:
    args: list[Any] = []
    ref = spec.references
    if ref is not None:
        if ref.deferred:
            args.append(ForeignKey(ref.target, deferrable=True, initially="DEFERRED"))
        else:
            args.append(ForeignKey(ref.target))
    return Column(
        spec.name, column_type(spec), *args, primary_key=spec.key, nullable=spec.nullable, index=spec.indexed or None
    )


def _table(record: type[Record]) -> Table:
    specs = field_specs(record)
    checks = [
        CheckConstraint(f"{s.name} IN ({', '.join(repr(c) for c in s.choices)})", name=s.name)
        for s in specs
        if s.choices is not None
    ]
    return Table(record.table, metadata, *(_column(s) for s in specs), *checks)


TABLES: dict[type[Record], Table] = {record: _table(record) for record in INDEX_RECORDS}
"""Every table of the index, keyed by its record class."""


def table_of(record: type[Record]) -> Table:
    return TABLES[record]


def to_row(record: Record) -> dict[str, Any]:
    """The column values of a record (field names are the column names)."""
    return record.model_dump()


def from_row(record: type[R], row: Mapping[str, Any]) -> R:
    """A record validated from a result row."""
    return record.model_validate(dict(row))
