"""``/rank``: a configuration's candidate sequences ordered by the learned makespan model."""

from __future__ import annotations

import weakref
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Response

from api.deps import StoreDep
from schemas.learning import RankRequest, RankResponse
from services.dataset.store import DatasetStore
from services.learning.errors import ModelNotFoundError, NoActiveModelError
from services.learning.ranking import Ranker
from services.learning.requests import answer

router = APIRouter(tags=["model"])

_rankers: weakref.WeakKeyDictionary[DatasetStore, Ranker] = weakref.WeakKeyDictionary()


async def get_ranker(store: StoreDep) -> Ranker:
    """One ranker (and its cache of loaded models) per open store, so per app."""
    ranker = _rankers.get(store)
    if ranker is None:
        ranker = _rankers.setdefault(store, Ranker(store))
    return ranker


RankerDep = Annotated[Ranker, Depends(get_ranker)]


@router.post("/rank", response_model=RankResponse)
def rank(request: RankRequest, ranker: RankerDep) -> Response:
    """Order ``sequences`` (or up to ``candidates`` drawn by the server) by predicted makespan.

    404 when the scope has no active model or the model version or configuration id is unknown; 422 for an
    unknown scope, a scope of another family, or a sequence that does not fit the configuration.
    """
    try:
        response = answer(ranker, request)
    except (NoActiveModelError, ModelNotFoundError) as exc:
        raise HTTPException(404, str(exc)) from None
    # serialised by pydantic's own encoder: FastAPI would validate the response again and walk it in Python
    return Response(response.model_dump_json(), media_type="application/json")
