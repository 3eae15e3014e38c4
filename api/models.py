"""Request and response bodies of the API that are not stored records (those come from ``schemas/``)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Generic, TypeVar

from pydantic import BaseModel, ConfigDict, Field, StrictInt, model_validator

from schemas import SceneConfig
from schemas.records import HEX64, JobRecord, JobState
from schemas.scene import MAX_OBJECTS, MAX_ROBOTS, Family

T = TypeVar("T")


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SampleRequest(Strict):
    """Sample a feasible scene of a family from a seed."""

    family: Family
    seed: StrictInt = Field(ge=0, lt=2**63)
    robots: StrictInt | None = Field(default=None, ge=1, le=MAX_ROBOTS)
    objects: StrictInt | None = Field(default=None, ge=1, le=MAX_OBJECTS)


class SceneCreated(BaseModel):
    id: str = Field(description="the configuration id (content hash of the scene)")
    scene_id: str = Field(description="the same id, under the name POST /jobs takes")
    family: str
    n_robots: int
    n_objects: int
    created: bool = Field(description="False when the scene was already stored")


class JobRequest(Strict):
    """A drop-and-replan job: start from one scene (``scene_id`` or inline ``scene``) or from ``configs``
    scenes sampled from ``family``."""

    scene_id: str | None = Field(default=None, pattern=HEX64)
    scene: SceneConfig | None = None
    family: Family | None = None
    configs: StrictInt = Field(default=1, ge=1, le=10_000)
    robots: StrictInt | None = Field(default=None, ge=1, le=MAX_ROBOTS)
    objects: StrictInt | None = Field(default=None, ge=1, le=MAX_OBJECTS)
    drops: StrictInt = Field(default=1, ge=0, le=1000)
    plans: StrictInt = Field(default=10, ge=1, le=1000)
    depth: StrictInt = Field(default=1, ge=0, le=5)
    seed: StrictInt = Field(default=0, ge=0, lt=2**63)
    budget_s: float = Field(default=10.0, gt=0.0, le=3600.0, description="search budget per configuration (s)")

    @model_validator(mode="after")
    def _one_start(self) -> JobRequest:
        given = [name for name in ("scene_id", "scene", "family") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of scene_id, scene or family (got {', '.join(given) or 'none'})")
        if self.family is None and (self.configs != 1 or self.robots is not None or self.objects is not None):
            raise ValueError("configs, robots and objects go with family (sampled scenes), not with a given scene")
        return self


class JobOut(BaseModel):
    id: str
    job_id: str
    kind: str
    state: JobState
    done: int = Field(description="units of work finished (configurations planned, or known not to be needed)")
    total: int = Field(description="units of work the job has at most")
    error: str | None
    params: dict[str, Any]
    created: datetime
    updated: datetime

    @classmethod
    def of(cls, job: JobRecord, params: dict[str, Any]) -> JobOut:
        return cls(
            id=job.job_id, job_id=job.job_id, kind=job.kind, state=job.state, done=job.done, total=job.total,
            error=job.error, params=params, created=job.created, updated=job.updated,
        )


class Page(BaseModel, Generic[T]):
    items: list[T]
    limit: int
    offset: int
    total: int | None = Field(default=None, description="matching rows (where counted)")
