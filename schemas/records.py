"""Stored records: the one definition of every row in the SQL index and in the trajectory Parquet files.

``services/dataset`` derives the SQLAlchemy tables and the Arrow schema from the fields below; column hints
(primary key, foreign key, index, JSON text, 32-bit integers) are plain markers in ``Annotated`` metadata,
so this module needs no database library. Ids are hashes of their inputs, so a unit of work that runs
twice produces the same ids and the index ignores the second insert.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Annotated, Any, ClassVar, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from schemas.scene import MAX_OBJECTS, MAX_ROBOTS, Family, SceneConfig
from schemas.task import Sequence

# --- column markers (read by services/dataset/tables.py and services/dataset/arrow.py) ---


@dataclass(frozen=True)
class Key:
    """Part of the table's primary key (several fields marked make a composite key)."""


@dataclass(frozen=True)
class Indexed:
    """A secondary index on this column."""


@dataclass(frozen=True)
class References:
    """A foreign key to ``"table.column"``; ``deferred``: checked at commit, so one transaction may insert
    the referring row before the referred one."""

    target: str
    deferred: bool = False


@dataclass(frozen=True)
class JsonText:
    """The column holds a JSON document as text (validated on input)."""


@dataclass(frozen=True)
class Int32:
    """A 32-bit integer column (the default integer width is 64 bits)."""


# --- value types ---


def _utc(value: datetime) -> datetime:
    """Naive datetimes (SQLite returns them) are UTC; aware ones are converted to UTC."""
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def _json_text(value: str) -> str:
    try:
        json.loads(value)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not a JSON document: {exc}") from None
    return value


def utc_now() -> datetime:
    return datetime.now(UTC)


HEX64 = r"^[0-9a-f]{64}$"
Hex64 = Annotated[str, Field(min_length=64, max_length=64, pattern=HEX64)]
"""A sha256 digest as 64 lowercase hex digits."""
UtcDateTime = Annotated[datetime, AfterValidator(_utc)]
Json = Annotated[str, JsonText(), AfterValidator(_json_text)]

RecordStatus = Literal["success", "failed", "aborted", "infeasible"]
RECORD_STATUSES: tuple[str, ...] = ("success", "failed", "aborted", "infeasible")
JobState = Literal["queued", "running", "done", "failed", "cancelled"]
JOB_STATES: tuple[str, ...] = ("queued", "running", "done", "failed", "cancelled")
SplitName = Literal["train", "val", "test"]
ModelObjective = Literal["mse", "pairwise"]


def canonical_json(value: Any) -> str:
    """Compact JSON with sorted keys: the form that ids are hashed from."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def sha256_hex(*parts: Any) -> str:
    """sha256 of the canonical JSON array of ``parts``."""
    return hashlib.sha256(canonical_json(list(parts)).encode()).hexdigest()


def sequence_json(sequence: Sequence) -> str:
    """The canonical JSON text of a sequence (as stored and as hashed)."""
    return canonical_json(sequence.model_dump(mode="json"))


def plan_id_for(configuration_id: str, sequence: Sequence, seed: int, code_version: str) -> str:
    """``sha256(configuration_id, canonical sequence JSON, seed, code_version)`` in hex."""
    return sha256_hex(configuration_id, sequence_json(sequence), seed, code_version)


def job_id_for(kind: str, params: dict[str, Any]) -> str:
    """The default id of a job: a hash of its kind and parameters, so a resubmission finds the same row."""
    return sha256_hex("job", kind, params)


class Record(BaseModel):
    """A stored row: immutable, strict about unknown fields; ``table`` names its SQL table."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    table: ClassVar[str]


# --- the SQL index ---


class ConfigurationRecord(Record):
    """An initial configuration (a SceneConfig); re-planning configurations name the plan they dropped from."""

    table: ClassVar[str] = "configurations"

    configuration_id: Annotated[Hex64, Key()]
    family: Annotated[Family, Indexed()]
    n_robots: int = Field(ge=1, le=MAX_ROBOTS)
    n_objects: int = Field(ge=1, le=MAX_OBJECTS)
    scene: Json
    parent_plan_id: Annotated[Hex64 | None, Indexed()] = None
    drop_step: int | None = Field(default=None, ge=0)
    feasible: bool = True
    infeasible_reason: str | None = None
    created: UtcDateTime = Field(default_factory=utc_now)

    @model_validator(mode="after")
    def _consistent(self) -> ConfigurationRecord:
        _parent_with_drop(self.parent_plan_id, self.drop_step)
        if self.feasible and self.infeasible_reason is not None:
            raise ValueError("a feasible configuration has no infeasible_reason")
        if not self.feasible and not self.infeasible_reason:
            raise ValueError("an infeasible configuration needs an infeasible_reason")
        return self

    @classmethod
    def from_scene(
        cls,
        scene: SceneConfig,
        parent_plan_id: str | None = None,
        drop_step: int | None = None,
        infeasible_reason: str | None = None,
    ) -> ConfigurationRecord:
        """The record of ``scene``: its id is :meth:`SceneConfig.content_hash`; a reason marks it infeasible."""
        return cls(
            configuration_id=scene.content_hash(),
            family=scene.family,
            n_robots=len(scene.robots),
            n_objects=len(scene.objects),
            scene=scene.model_dump_json(),
            parent_plan_id=parent_plan_id,
            drop_step=drop_step,
            feasible=infeasible_reason is None,
            infeasible_reason=infeasible_reason,
        )

    def scene_config(self) -> SceneConfig:
        return SceneConfig.model_validate_json(self.scene)


class PlanRecord(Record):
    """One planning attempt from a configuration; ``file``/``row_group``/``sha256`` locate its trajectory.

    ``sha256`` is the digest of the trajectory arrays (see ``services.dataset.arrow.trajectory_sha256``);
    ``full_makespan`` is the makespan counted from the start of the original plan (drop step + makespan
    for a re-plan, the makespan itself for an original).
    """

    table: ClassVar[str] = "plans"

    plan_id: Annotated[Hex64, Key()]
    configuration_id: Annotated[Hex64, References("configurations.configuration_id"), Indexed()]
    parent_plan_id: Annotated[Hex64 | None, References("plans.plan_id", deferred=True), Indexed()] = None
    drop_step: int | None = Field(default=None, ge=0)
    family: Annotated[Family, Indexed()]
    n_robots: int = Field(ge=1, le=MAX_ROBOTS)
    n_objects: int = Field(ge=1, le=MAX_OBJECTS)
    sequence: Json
    makespan: Annotated[int | None, Indexed()] = Field(default=None, ge=0)
    full_makespan: int | None = Field(default=None, ge=0)
    planning_time_s: float = Field(ge=0.0)
    status: Annotated[RecordStatus, Indexed()]
    failure_reason: str | None = None
    seed: int = Field(ge=0, lt=2**63)
    code_version: str = Field(min_length=1, max_length=64)
    file: Annotated[str | None, References("files.file")] = Field(default=None, max_length=512)
    row_group: int | None = Field(default=None, ge=0)
    sha256: Hex64 | None = None
    created: UtcDateTime = Field(default_factory=utc_now)

    @model_validator(mode="after")
    def _consistent(self) -> PlanRecord:
        _parent_with_drop(self.parent_plan_id, self.drop_step)
        if self.status == "success" and self.makespan is None:
            raise ValueError("a successful plan needs a makespan")
        located = (self.file is None, self.row_group is None, self.sha256 is None)
        if len(set(located)) != 1:
            raise ValueError("file, row_group and sha256 go together: all set (stored trajectory) or none")
        return self

    @classmethod
    def for_sequence(
        cls,
        configuration: ConfigurationRecord,
        sequence: Sequence,
        *,
        seed: int,
        code_version: str,
        status: RecordStatus,
        planning_time_s: float,
        makespan: int | None = None,
        full_makespan: int | None = None,
        failure_reason: str | None = None,
    ) -> PlanRecord:
        """A plan of ``sequence`` from ``configuration``; parent, drop step and sizes come from it.

        ``full_makespan`` defaults to the makespan (original) or drop step + makespan (re-plan).
        """
        if full_makespan is None and makespan is not None:
            full_makespan = makespan + (configuration.drop_step or 0)
        return cls(
            plan_id=plan_id_for(configuration.configuration_id, sequence, seed, code_version),
            configuration_id=configuration.configuration_id,
            parent_plan_id=configuration.parent_plan_id,
            drop_step=configuration.drop_step,
            family=configuration.family,
            n_robots=configuration.n_robots,
            n_objects=configuration.n_objects,
            sequence=sequence_json(sequence),
            makespan=makespan,
            full_makespan=full_makespan,
            planning_time_s=planning_time_s,
            status=status,
            failure_reason=failure_reason,
            seed=seed,
            code_version=code_version,
        )

    def sequence_model(self) -> Sequence:
        return Sequence.model_validate_json(self.sequence)


class FileRecord(Record):
    """A closed trajectory file: its path relative to the data root, digest, size and row count."""

    table: ClassVar[str] = "files"

    file: Annotated[str, Key()] = Field(min_length=1, max_length=512)
    sha256: Hex64
    bytes: int = Field(ge=0)
    rows: int = Field(ge=0)
    created: UtcDateTime = Field(default_factory=utc_now)


class JobRecord(Record):
    """A unit of background work and its progress (``done`` of ``total``)."""

    table: ClassVar[str] = "jobs"

    job_id: Annotated[str, Key()] = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    kind: Annotated[str, Indexed()] = Field(min_length=1, max_length=32)
    params: Json = "{}"
    state: Annotated[JobState, Indexed()] = "queued"
    done: int = Field(default=0, ge=0)
    total: int = Field(default=0, ge=0)
    error: str | None = None
    created: UtcDateTime = Field(default_factory=utc_now)
    updated: UtcDateTime = Field(default_factory=utc_now)


class ModelRecord(Record):
    """A trained makespan model in the registry; weights are loaded only when their sha256 matches."""

    table: ClassVar[str] = "models"

    version: Annotated[str, Key()] = Field(min_length=1, max_length=64)
    scope: Annotated[str, Indexed()] = Field(min_length=1, max_length=32, description="a family or 'unified'")
    metrics: Json = "{}"
    weights_sha256: Hex64
    weights_file: str | None = Field(default=None, max_length=512)
    data_summary: Json = "{}"
    active: Annotated[bool, Indexed()] = False
    created: UtcDateTime = Field(default_factory=utc_now)
    objective: ModelObjective = Field(default="mse", description="training loss: mse, or mse plus pairwise ranking")
    architecture: Json = Field(default="{}", description="the network's shape, to rebuild it before loading weights")
    plans_seen: int = Field(default=0, ge=0, description="successful plans of the scope in the index when trained")


class DatasetRecord(Record):
    """A named selection of plans (its filter as JSON) that training splits refer to."""

    table: ClassVar[str] = "datasets"

    dataset_id: Annotated[str, Key()] = Field(min_length=1, max_length=64)
    name: Annotated[str, Indexed()] = Field(min_length=1, max_length=128)
    filters: Json = "{}"
    created: UtcDateTime = Field(default_factory=utc_now)


class SplitRecord(Record):
    """Which split a configuration belongs to in a dataset (never one configuration in two splits)."""

    table: ClassVar[str] = "splits"

    dataset_id: Annotated[str, Key(), References("datasets.dataset_id")] = Field(min_length=1, max_length=64)
    configuration_id: Annotated[Hex64, Key(), References("configurations.configuration_id")]
    split: SplitName


INDEX_RECORDS: tuple[type[Record], ...] = (
    ConfigurationRecord,
    FileRecord,
    PlanRecord,
    JobRecord,
    ModelRecord,
    DatasetRecord,
    SplitRecord,
)
"""Every table of the SQL index, in an order where referred tables come first."""


# --- the trajectory Parquet files ---


class TrajectoryRow(BaseModel):
    """One time step of one plan. Flattened arrays, row-major: ``q`` R×6, ``ee`` R×7 (x, y, z, qw, qx, qy,
    qz), ``objects`` O×7, ``held`` R (index into the plan's object ids, -1 when nothing is held)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    plan_id: Hex64 = Field(description="the plan (plans.plan_id in the index)")
    step: Annotated[int, Int32()] = Field(ge=0, description="time step, 0 … makespan")
    q: list[float] = Field(description="joint angles (rad), robots × 6, row-major")
    ee: list[float] = Field(description="end-effector poses, robots × (x, y, z, qw, qx, qy, qz), row-major")
    objects: list[float] = Field(description="object poses, objects × (x, y, z, qw, qx, qy, qz), row-major")
    held: list[Annotated[int, Int32()]] = Field(
        description="per robot, the index of the object it holds in the plan's object_ids, or -1"
    )


# --- queries ---


class PlanFilter(BaseModel):
    """Filters of a plan listing; every given field must match (``None``: any)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    family: Family | None = None
    n_robots: int | None = Field(default=None, ge=1, le=MAX_ROBOTS)
    n_objects: int | None = Field(default=None, ge=1, le=MAX_OBJECTS)
    makespan_min: int | None = Field(default=None, ge=0)
    makespan_max: int | None = Field(default=None, ge=0)
    status: RecordStatus | None = None
    parent_plan_id: str | None = Field(default=None, max_length=64)
    configuration_id: str | None = Field(default=None, max_length=64)
    replans: bool | None = Field(default=None, description="True: re-plans only; False: originals only")


class Distribution(BaseModel):
    """Summary of a set of makespans (steps): count, moments, quantiles and a histogram."""

    count: int = 0
    min: float | None = None
    max: float | None = None
    mean: float | None = None
    std: float | None = None
    quantiles: dict[str, float] = Field(default_factory=dict, description="p05, p25, p50, p75, p95")
    edges: list[float] = Field(default_factory=list, description="histogram bin edges")
    counts: list[int] = Field(default_factory=list, description="histogram counts per bin")


class FamilyStats(BaseModel):
    """Per family: plan counts by status and the makespan distributions of successful plans."""

    configurations: int = 0
    plans: int = 0
    by_status: dict[str, int] = Field(default_factory=dict)
    originals: Distribution = Field(default_factory=Distribution, description="makespans of original plans")
    replans: Distribution = Field(default_factory=Distribution, description="makespans of re-plans")
    full: Distribution = Field(default_factory=Distribution, description="full makespans of re-plans")


class DatasetStats(BaseModel):
    """What the index holds."""

    configurations: int = 0
    infeasible_configurations: int = 0
    plans: int = 0
    files: int = 0
    by_status: dict[str, int] = Field(default_factory=dict)
    families: dict[str, FamilyStats] = Field(default_factory=dict)


ProblemKind = Literal[
    "missing_file", "unreadable", "size_mismatch", "hash_mismatch", "rows_mismatch", "orphan", "bad_row_group",
    "trajectory_mismatch",
]


class Problem(BaseModel):
    """One inconsistency between the index and the files on disk."""

    kind: ProblemKind
    file: str | None = None
    plan_id: str | None = None
    detail: str = ""


class VerifyReport(BaseModel):
    """The result of a verify pass: problems found and temporary files swept."""

    files_checked: int = 0
    plans_checked: int = 0
    problems: list[Problem] = Field(default_factory=list)
    swept: list[str] = Field(default_factory=list, description="leftover temporary files removed")

    @property
    def ok(self) -> bool:
        return not self.problems


def _parent_with_drop(parent_plan_id: str | None, drop_step: int | None) -> None:
    if (parent_plan_id is None) != (drop_step is None):
        raise ValueError("parent_plan_id and drop_step go together: both (a re-plan) or neither (an original)")


__all__ = [
    "INDEX_RECORDS",
    "JOB_STATES",
    "RECORD_STATUSES",
    "ConfigurationRecord",
    "DatasetRecord",
    "DatasetStats",
    "Distribution",
    "FamilyStats",
    "FileRecord",
    "Indexed",
    "Int32",
    "JobRecord",
    "JsonText",
    "Key",
    "ModelRecord",
    "PlanFilter",
    "PlanRecord",
    "Problem",
    "Record",
    "References",
    "SplitRecord",
    "TrajectoryRow",
    "VerifyReport",
    "job_id_for",
    "plan_id_for",
    "sequence_json",
]
