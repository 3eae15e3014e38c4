"""Introspection of record fields: the one reading of ``schemas/records.py`` that tables and Arrow share."""

from __future__ import annotations

import types
from dataclasses import dataclass
from datetime import datetime
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from annotated_types import MaxLen
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from schemas.records import Indexed, Int32, JsonText, Key, References

SCALARS: tuple[type, ...] = (str, int, float, bool, datetime)


@dataclass(frozen=True)
class FieldSpec:
    """What a stored column needs to know about one field."""

    name: str
    kind: type  # one of SCALARS, or list
    nullable: bool
    markers: tuple[Any, ...]
    max_length: int | None = None
    choices: tuple[str, ...] | None = None  # Literal values
    item: FieldSpec | None = None  # element of a list field
    description: str | None = None

    def has(self, marker: type) -> bool:
        return any(isinstance(m, marker) for m in self.markers)

    def marker(self, marker: type) -> Any:
        return next((m for m in self.markers if isinstance(m, marker)), None)

    @property
    def key(self) -> bool:
        return self.has(Key)

    @property
    def indexed(self) -> bool:
        return self.has(Indexed)

    @property
    def json_text(self) -> bool:
        return self.has(JsonText)

    @property
    def int32(self) -> bool:
        return self.has(Int32)

    @property
    def references(self) -> References | None:
        ref: References | None = self.marker(References)
        return ref


def field_specs(model: type[BaseModel]) -> list[FieldSpec]:
    """One spec per field of ``model``, in declaration order."""
    return [_spec(name, info) for name, info in model.model_fields.items()]


def _spec(name: str, info: FieldInfo) -> FieldSpec:
    spec = _from_annotation(name, info.annotation, list(info.metadata))
    if info.description:
        spec = FieldSpec(**{**spec.__dict__, "description": info.description})
    return spec


def _from_annotation(name: str, annotation: Any, metadata: list[Any]) -> FieldSpec:
    nullable = False
    while True:
        origin = get_origin(annotation)
        if origin is Annotated:
            base, *extra = get_args(annotation)
            metadata.extend(_flatten(extra))
            annotation = base
        elif origin in (Union, types.UnionType):
            args = [a for a in get_args(annotation) if a is not type(None)]
            if len(args) != 1:
                raise TypeError(f"field {name!r}: only X | None unions can be stored, got {annotation}")
            nullable = True
            annotation = args[0]
        else:
            break
    markers = tuple(m for m in metadata if isinstance(m, Key | Indexed | References | JsonText | Int32))
    max_length = next((m.max_length for m in metadata if isinstance(m, MaxLen)), None)
    if get_origin(annotation) is Literal:
        choices = tuple(str(v) for v in get_args(annotation))
        return FieldSpec(name, str, nullable, markers, max(len(c) for c in choices), choices)
    if get_origin(annotation) is list:
        (item_type,) = get_args(annotation)
        item = _from_annotation(f"{name}[]", item_type, [])
        return FieldSpec(name, list, nullable, markers, max_length, item=item)
    if annotation not in SCALARS:
        raise TypeError(f"field {name!r}: type {annotation} cannot be stored; allowed: str, int, float, bool, datetime")
    return FieldSpec(name, annotation, nullable, markers, max_length)


def _flatten(metadata: list[Any]) -> list[Any]:
    """Constraints given as ``Field(...)`` inside ``Annotated`` arrive as a FieldInfo; unpack its metadata."""
    out: list[Any] = []
    for m in metadata:
        out.extend(m.metadata if isinstance(m, FieldInfo) else [m])
    return out
