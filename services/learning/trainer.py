"""One training job: load a scope's plans, split, fit, write the logs, register (and activate) the model.

The CLI and the training worker both call :func:`train_and_register`; :func:`refit_due` is the worker's
rule for refitting on its own (enough new plans since the scope's last model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from schemas.records import ModelRecord
from services.dataset.store import DatasetStore
from services.learning import dataset, registry
from services.learning.curves import write_training_logs
from services.learning.training import ProgressFn, TrainParams, TrainResult, params_dict, train


@dataclass(frozen=True)
class TrainOutcome:
    record: ModelRecord
    result: TrainResult
    files: list[Path]


def data_summary(split: dataset.Split, full: dataset.TrainingData) -> dict[str, Any]:
    """What the model saw: plan and configuration counts, per family, and the split."""
    return {
        "plans": len(full),
        "configurations": len(full.configuration_ids),
        "root_configurations": len(set(full.roots)),
        "split_by": split.by,
        "families": full.families,
        "train_plans": len(split.train),
        "test_plans": len(split.test),
        "train_roots": len(split.train_roots),
        "test_roots": list(split.test_roots),
        "makespan_max": float(full.makespans.max()),
        "makespan_min": float(full.makespans.min()),
    }


def train_and_register(
    store: DatasetStore,
    params: TrainParams,
    progress: ProgressFn | None = None,
    activate: bool = True,
    request_id: str | None = None,
) -> TrainOutcome:
    """Train a model of ``params.scope`` on every successful plan of the scope and register it;
    ``request_id`` (kept in the data summary) lets a redelivered training task find its model."""
    plans_seen = registry.count_plans_of(store, params.scope)
    full = dataset.load(store, params.scope, params.with_derived, with_failures=params.failures_last,
                        joint=params.joint_replay, waits=params.waiting_replay)
    split = dataset.split(full, params.seed)
    result = train(split, params, progress)
    version = registry.new_version(params.scope)
    metrics = {**result.metrics, "params": params_dict(params), "wall_s": round(result.wall_s, 3)}
    summary = data_summary(split, full)
    if request_id is not None:
        summary["request_id"] = request_id
    log_dir = registry.weights_path(store.root, str(PurePosixPath(registry.MODELS_DIR, params.scope, version)))
    title = f"{params.scope} ({params.objective}): {len(split.train)} train / {len(split.test)} test plans"
    files = write_training_logs(log_dir, result.log, metrics, title)
    record = registry.register(
        store, result.net, params.scope, objective=params.objective, metrics=metrics, data_summary=summary,
        plans_seen=plans_seen, activate=activate, version=version,
    )
    return TrainOutcome(record, result, files)


def new_plans_since_last(store: DatasetStore, scope: str) -> int:
    """Successful plans of ``scope`` added since its latest model (all of them when there is none)."""
    last = registry.latest(store, scope)
    seen = 0 if last is None else last.plans_seen
    return registry.count_plans_of(store, scope) - seen


def refit_due(store: DatasetStore, scope: str, threshold: int) -> bool:
    return new_plans_since_last(store, scope) >= max(1, threshold)


def final_losses(result: TrainResult) -> dict[str, float]:
    """The last logged train and test losses (as the curves end)."""
    out: dict[str, float] = {}
    for split in ("train", "test"):
        rows = [r for r in result.log if r.split == split]
        if rows:
            last = rows[-1]
            out.update({f"{split}_mse": last.mse, f"{split}_avg_scaled": last.avg_scaled,
                        f"{split}_avg_normalized": last.avg_normalized})
    return {k: v for k, v in out.items() if not math.isnan(v)}
