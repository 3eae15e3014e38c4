"""The Arrow schema of trajectory rows, derived from ``schemas.records.TrajectoryRow``, and the conversion
between a :class:`Trajectory` and the Arrow table of its rows."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pyarrow as pa

from schemas.records import TrajectoryRow
from schemas.trajectory import NOT_HELD, Trajectory
from services.dataset.errors import CorruptDataError, StoreInputError
from services.dataset.fields import FieldSpec, field_specs

POSE = 7
JOINTS = 6


def arrow_type(spec: FieldSpec) -> pa.DataType:
    """The Arrow type of a field; list elements are never null."""
    if spec.kind is list:
        assert spec.item is not None
        return pa.list_(pa.field("element", arrow_type(spec.item), nullable=False))
    if spec.kind is str:
        return pa.string()
    if spec.kind is int:
        return pa.int32() if spec.int32 else pa.int64()
    if spec.kind is float:
        return pa.float64()
    if spec.kind is bool:
        return pa.bool_()
    raise TypeError(f"field {spec.name!r} of kind {spec.kind.__name__} has no Arrow type")


def _arrow_field(spec: FieldSpec) -> pa.Field:
    meta = {b"description": spec.description.encode()} if spec.description else None
    return pa.field(spec.name, arrow_type(spec), nullable=spec.nullable, metadata=meta)


TRAJECTORY_SCHEMA: pa.Schema = pa.schema([_arrow_field(s) for s in field_specs(TrajectoryRow)])
"""One row per time step of a plan (file-level metadata is added by the writer)."""


def check_trajectory(traj: Trajectory) -> None:
    """Refuse a trajectory that cannot be stored faithfully: no steps, non-finite values, bad holder index."""
    where = f"trajectory of robots {list(traj.robot_ids)}"
    if traj.steps == 0:
        raise StoreInputError(f"{where} has no steps; a stored trajectory has at least one")
    for name in ("q", "ee", "objects"):
        if not np.isfinite(getattr(traj, name)).all():
            raise StoreInputError(f"{where}: {name} holds NaN or infinite values; only finite values are stored")
    held = traj.held
    if held.size and (held.min() < NOT_HELD or held.max() >= len(traj.object_ids)):
        raise StoreInputError(f"{where}: held indices must be -1 or in [0, {len(traj.object_ids)})")


def trajectory_table(plan_id: str, traj: Trajectory) -> pa.Table:
    """The rows of one plan's trajectory, in the columns of :data:`TRAJECTORY_SCHEMA`.

    Columns are built from the numpy buffers directly: ``pa.array`` would import pandas on its first call
    when pandas is installed, a quarter of a second that the first write of every process would pay.
    """
    T, R, n_obj = traj.steps, len(traj.robot_ids), len(traj.object_ids)
    columns = {
        "plan_id": _repeated_string(plan_id, T),
        "step": _primitive(np.arange(T, dtype=np.int32), pa.int32()),
        "q": _list_column("q", traj.q, R * JOINTS, T),
        "ee": _list_column("ee", traj.ee, R * POSE, T),
        "objects": _list_column("objects", traj.objects, n_obj * POSE, T),
        "held": _list_column("held", traj.held.astype(np.int32), R, T),
    }
    return pa.Table.from_arrays([columns[f.name] for f in TRAJECTORY_SCHEMA], schema=TRAJECTORY_SCHEMA)


_NUMPY_OF = {pa.float64(): np.float64, pa.float32(): np.float32, pa.int32(): np.int32, pa.int64(): np.int64}


def _primitive(values: np.ndarray, arrow_type: pa.DataType) -> pa.Array:
    flat = np.ascontiguousarray(values, dtype=_NUMPY_OF[arrow_type]).reshape(-1)
    return pa.Array.from_buffers(arrow_type, len(flat), [None, pa.py_buffer(flat)])


def _repeated_string(value: str, count: int) -> pa.Array:
    encoded = value.encode()
    offsets = np.arange(count + 1, dtype=np.int32) * len(encoded)
    return pa.Array.from_buffers(pa.string(), count, [None, pa.py_buffer(offsets), pa.py_buffer(encoded * count)])


def _list_column(name: str, values: np.ndarray, width: int, steps: int) -> pa.Array:
    list_type = TRAJECTORY_SCHEMA.field(name).type
    flat = _primitive(values, list_type.value_type)
    offsets = _primitive(np.arange(steps + 1, dtype=np.int32) * width, pa.int32())
    return pa.ListArray.from_arrays(offsets, flat, type=list_type)


def table_trajectory(table: pa.Table, robot_ids: list[str], object_ids: list[str]) -> Trajectory:
    """The :class:`Trajectory` of one plan's rows (in step order)."""
    T, R, n_obj = table.num_rows, len(robot_ids), len(object_ids)
    steps = table.column("step").to_numpy()
    if not np.array_equal(steps, np.arange(T)):
        raise CorruptDataError(f"trajectory rows are not the steps 0 … {T - 1} in order")

    def values(name: str, width: int, dtype: type) -> np.ndarray:
        col = table.column(name).combine_chunks()
        flat = col.flatten().to_numpy(zero_copy_only=False).astype(dtype, copy=False)
        if flat.size != T * width:
            raise CorruptDataError(f"column {name} holds {flat.size} values; expected {T} steps × {width}")
        return flat

    return Trajectory(
        robot_ids=tuple(robot_ids),
        object_ids=tuple(object_ids),
        q=values("q", R * JOINTS, np.float64).reshape(T, R, JOINTS),
        ee=values("ee", R * POSE, np.float64).reshape(T, R, POSE),
        objects=values("objects", n_obj * POSE, np.float64).reshape(T, n_obj, POSE),
        held=values("held", R, np.int64).reshape(T, R),
    )


def trajectory_sha256(traj: Trajectory) -> str:
    """A digest of the trajectory's content: ids, shapes and the little-endian array bytes."""
    h = hashlib.sha256()
    header = {"robot_ids": list(traj.robot_ids), "object_ids": list(traj.object_ids), "steps": traj.steps}
    h.update(json.dumps(header, sort_keys=True).encode())
    for arr, dtype in ((traj.q, "<f8"), (traj.ee, "<f8"), (traj.objects, "<f8"), (traj.held, "<i8")):
        h.update(np.ascontiguousarray(arr, dtype=dtype).tobytes())
    return h.hexdigest()
