"""Request and response bodies of ``/rank`` and ``/models`` (and the JSON of ``retamp rank``)."""

from __future__ import annotations

import json
from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from schemas.records import HEX64, ModelRecord
from schemas.scene import Family, SceneConfig
from schemas.task import Sequence

MAX_RANK_CANDIDATES = 1000
MAX_RANK_SEQUENCES = 1000


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SampledConfiguration(_Strict):
    """A configuration sampled from a family and a seed (as ``retamp scene sample``)."""

    family: Family
    seed: int = Field(ge=0, lt=2**63)


class StoredConfiguration(_Strict):
    """A configuration already in the index, by its id."""

    id: str = Field(pattern=HEX64)


class RankRequest(_Strict):
    """Rank ``sequences`` (or up to ``candidates`` drawn from the configuration) by predicted makespan."""

    configuration: SampledConfiguration | StoredConfiguration | SceneConfig | str = Field(
        description="an inline SceneConfig, {\"family\", \"seed\"} to sample one, or a stored configuration id "
        "(as a string or {\"id\"})"
    )
    sequences: list[Sequence] | None = Field(
        default=None, max_length=MAX_RANK_SEQUENCES, description="candidates; omitted: drawn by the server"
    )
    scope: str | None = Field(default=None, description="a family or 'unified'; default the configuration's family")
    candidates: int = Field(default=100, ge=1, le=MAX_RANK_CANDIDATES, description="how many to draw")
    model_version: str | None = Field(default=None, max_length=64, description="default: the scope's active model")


class RankedSequenceOut(BaseModel):
    rank: int = Field(description="0 = predicted fastest")
    sequence: Sequence
    predicted_makespan: float = Field(description="predicted makespan in time steps")


class RankResponse(BaseModel):
    model_version: str
    scope: str
    configuration_id: str
    enumerated: bool = Field(description="True when the candidates were drawn by the server")
    space_size: int | None = Field(default=None, description="valid sequences of the configuration, when drawn")
    ranked: list[RankedSequenceOut]


class ModelOut(BaseModel):
    """A registered model, with its metrics and the data it saw as JSON objects."""

    version: str
    scope: str
    objective: str
    active: bool
    created: datetime
    weights_sha256: str
    plans_seen: int
    metrics: dict[str, Any]
    data_summary: dict[str, Any]
    architecture: dict[str, Any]

    @classmethod
    def of(cls, record: ModelRecord) -> ModelOut:
        return cls(
            version=record.version, scope=record.scope, objective=record.objective, active=record.active,
            created=record.created, weights_sha256=record.weights_sha256, plans_seen=record.plans_seen,
            metrics=json.loads(record.metrics), data_summary=json.loads(record.data_summary),
            architecture=json.loads(record.architecture),
        )


class TrainRequest(_Strict):
    """Ask the training worker for a model of ``scope``; ``force``: refit even without enough new plans."""

    scope: str = "unified"
    force: bool = True
    epochs: int = Field(default=30, ge=1, le=10_000)
    objective: str = Field(default="pairwise", description="pairwise (mse plus a ranking loss within each "
                           "configuration: the default of `retamp train` and of the refits), or mse")
    joint_replay: bool = Field(
        default=False,
        description="add the task planner's straight-move timing of each sequence to the features (ranking with "
        "the model then costs tens of ms a sequence)",
    )
    waiting_replay: bool = Field(
        default=False,
        description="with joint_replay: add its timing with the motions checked against the other robots and "
        "waiting for the way to clear (the arms' interference; ranking then costs tens of ms more a sequence)",
    )
    anchored_prior: bool = Field(
        default=False,
        description="start each network from the best linear fit of its makespan proxy (span, or jspan with "
        "joint_replay) and learn only the correction",
    )
    stop_window: int = Field(
        default=1, ge=1, le=99,
        description="keep the weights at the centre of the run of this many successive test evaluations with the "
        "best mean ρ (1: the single best evaluation)",
    )


class TrainQueued(BaseModel):
    scope: str
    queued: bool
    task: str = Field(description="the Celery task name")
