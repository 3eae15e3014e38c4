"""The training task: refit a scope's makespan model when asked, or when enough new plans came in.

``force`` trains whatever the count of new plans; otherwise the task trains only when the plans added
since the scope's latest model reach ``settings.retrain_threshold``, and a dataset too small to split (plans
of one configuration) is reported, not raised: a job that finishes asks for such refits routinely. A
redelivered message finds the model its request already produced (``request_id`` in the model's data
summary) and trains nothing.
"""

from __future__ import annotations

import json
from typing import cast

from celery import Task, shared_task

from retamp.errors import InvalidInputError
from services.learning import registry
from services.learning.trainer import refit_due, train_and_register
from services.learning.training import TrainParams
from workers.app import RetampCelery

TRAIN = "retamp.train"
RECENT_MODELS = 50


@shared_task(name=TRAIN, bind=True, max_retries=0)
def train(
    self: Task, scope: str, force: bool = False, epochs: int = 30, objective: str = "pairwise", request_id: str = "",
    joint_replay: bool = False, waiting_replay: bool = False, anchored_prior: bool = False, stop_window: int = 1,
) -> str:
    """Returns the new model's version, ``"up to date"`` or the version an earlier delivery made."""
    app = cast(RetampCelery, self.app)
    store = app.store()
    if request_id:
        for model in registry.list_models(store, scope, limit=RECENT_MODELS):
            if json.loads(model.data_summary).get("request_id") == request_id:
                return model.version
    if not force and not refit_due(store, scope, app.settings.retrain_threshold):
        return "up to date"
    params = TrainParams(scope=scope, epochs=epochs, objective=objective, joint_replay=joint_replay,
                         waiting_replay=waiting_replay, anchored_prior=anchored_prior, stop_window=stop_window)
    try:
        outcome = train_and_register(store, params, request_id=request_id or None)
    except InvalidInputError as exc:
        if force:
            raise
        return f"not trained: {exc}"
    return outcome.record.version
