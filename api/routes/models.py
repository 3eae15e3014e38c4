"""``/models``: the model registry, and asking the training worker for a new model."""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query

from api.deps import DispatcherDep, StoreDep, TokenDep
from retamp.errors import InvalidInputError
from schemas.learning import ModelOut, TrainQueued, TrainRequest
from services.learning import registry
from services.learning.errors import ModelNotFoundError
from services.learning.scopes import check_scope
from services.learning.targets import OBJECTIVES

router = APIRouter(tags=["model"])

TRAIN_TASK = "retamp.train"


@router.get("/models", response_model=list[ModelOut])
def list_models(
    store: StoreDep,
    scope: Annotated[str | None, Query(description="a family or 'unified'")] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Annotated[int, Query(ge=0)] = 0,
) -> list[ModelOut]:
    """Registered models, newest first."""
    return [ModelOut.of(m) for m in registry.list_models(store, scope, limit, offset)]


@router.get("/models/{version}", response_model=ModelOut)
def get_model(version: str, store: StoreDep) -> ModelOut:
    try:
        return ModelOut.of(registry.get(store, version))
    except ModelNotFoundError as exc:
        raise HTTPException(404, str(exc)) from None


@router.post("/models/train", status_code=202, dependencies=[TokenDep], response_model=TrainQueued)
def train(request: TrainRequest, dispatcher: DispatcherDep) -> TrainQueued:
    """Enqueue a training task on the ``training`` queue; ranking goes on with the current model meanwhile."""
    check_scope(request.scope)
    if request.objective not in OBJECTIVES:
        raise InvalidInputError(f"unknown objective {request.objective!r}; known: {', '.join(OBJECTIVES)}")
    if request.waiting_replay and not request.joint_replay:
        raise InvalidInputError("waiting_replay needs joint_replay: its columns follow the joint replay's")
    dispatcher.submit(TRAIN_TASK, request.scope, request.force, request.epochs, request.objective, uuid.uuid4().hex,
                      request.joint_replay, request.waiting_replay, request.anchored_prior, request.stop_window)
    return TrainQueued(scope=request.scope, queued=True, task=TRAIN_TASK)
