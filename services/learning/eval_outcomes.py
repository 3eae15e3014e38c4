"""``outcomes.json``: what an evaluation's measures are computed from, and the evaluation rebuilt from it.

Per configuration it holds the scene, the candidates, every attempt of every repeat (makespan or null,
compute seconds), each model's predictions and the random orders; beside them the evaluation's parameters
and the configurations it skipped. Planning is nearly all of an evaluation's cost, and the attempts do not
depend on the models, so :func:`replay` ranks the same attempts with other models in seconds: a new model
is compared with an old one on the very plans the old one was measured on.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from retamp.errors import InvalidInputError
from schemas import SceneConfig, Sequence
from schemas.records import ModelRecord
from services.dataset.store import DatasetStore
from services.learning.evaluation import (
    Attempt,
    ConfigurationRun,
    EvalParams,
    Evaluation,
    Skipped,
    check_models,
    predictions_of,
)
from services.learning.ranking import Ranker

FILE = "outcomes.json"


COMPARABLE = ("family", "candidates", "repeats", "sequence_budget_s", "planner", "min_valid")
"""Parameters that must agree for two evaluations' configurations to be measured as one set."""


def to_json(
    params: EvalParams, evaluation: Evaluation, wall_s: float, sources: list[dict[str, Any]] | None = None
) -> dict[str, Any]:
    """``wall_s``: the wall time of the evaluation that planned the attempts (kept through replays);
    ``sources``: the evaluations a merged file was made of (see :func:`merge`)."""
    return {
        "params": params.__dict__,
        "wall_s": wall_s,
        **({"sources": sources} if sources else {}),
        "skipped": [s.__dict__ for s in evaluation.skipped],
        "configurations": [
            {
                "configuration_id": r.scene.content_hash(),
                "scene": r.scene.model_dump(mode="json"),
                "space_size": r.space_size,
                "planning_s": r.planning_s,
                "candidates": [c.model_dump(mode="json") for c in r.candidates],
                "attempts": attempts_to_json(r.attempts),
                "predictions": {version: p.tolist() for version, p in r.predictions.items()},
                "random_orders": [o.tolist() for o in r.random_orders],
            }
            for r in evaluation.runs
        ],
    }


def attempts_to_json(attempts: list[list[Attempt]]) -> list[list[dict[str, Any]]]:
    """Every repeat's attempts, as outcomes files hold them."""
    return [[{"makespan": a.makespan, "compute_s": a.compute_s} for a in rep] for rep in attempts]


def attempts_from_json(raw: Any) -> list[list[Attempt]]:
    """The attempts :func:`attempts_to_json` wrote; KeyError, TypeError or ValueError where they are not."""
    return [[Attempt(a["makespan"], float(a["compute_s"])) for a in rep] for rep in raw]


def read(folder: Path) -> dict[str, Any]:
    """The outcomes of the evaluation written to ``folder``."""
    path = folder / FILE
    if not path.is_file():
        raise InvalidInputError(f"{path} does not exist; give the --out folder of an earlier retamp evaluate")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"{path} is not JSON: {exc}") from None
    if not isinstance(doc, dict) or not {"params", "configurations"} <= doc.keys():
        raise InvalidInputError(f"{path} is not an outcomes file of retamp evaluate (no params and configurations)")
    return doc


def merge(docs: list[tuple[Path, dict[str, Any]]]) -> dict[str, Any]:
    """One outcomes document holding the configurations of several evaluations (``(folder, document)``
    pairs), so that one report gives the medians over all of them.

    The evaluations must have been planned alike (:data:`COMPARABLE`), and no configuration may appear
    twice: it would count twice in every median. The merged parameters take the first evaluation's seed;
    ``sources`` names each evaluation with its seed, configurations and wall time."""
    if len(docs) == 1:
        return docs[0][1]
    first_folder, first = docs[0]
    sources: list[dict[str, Any]] = []
    seen: dict[str, Path] = {}
    for folder, doc in docs:
        params = doc["params"]
        for key in COMPARABLE:
            if params.get(key) != first["params"].get(key):
                raise InvalidInputError(
                    f"{folder} was planned with {key}={params.get(key)!r} and {first_folder} with "
                    f"{key}={first['params'].get(key)!r}; only evaluations planned alike "
                    f"({', '.join(COMPARABLE)}) can be reported as one"
                )
        for c in doc["configurations"]:
            cid = str(c.get("configuration_id"))
            if cid in seen:
                raise InvalidInputError(
                    f"configuration {cid} is in both {seen[cid]} and {folder}; a configuration given twice would "
                    "count twice in the medians"
                )
            seen[cid] = folder
        sources += doc.get("sources") or [{
            "folder": str(folder), "seed": params.get("seed"), "configs": len(doc["configurations"]),
            "wall_s": float(doc.get("wall_s", 0.0)),
        }]
    configurations = [c for _, doc in docs for c in doc["configurations"]]
    return {
        "params": {**first["params"], "configs": len(configurations),
                   "workers": max(int(doc["params"].get("workers", 1)) for _, doc in docs)},
        "wall_s": sum(float(doc.get("wall_s", 0.0)) for _, doc in docs),
        "sources": sources,
        "skipped": [s for _, doc in docs for s in doc.get("skipped", [])],
        "configurations": configurations,
    }


def replay(
    store: DatasetStore, doc: dict[str, Any], models: list[ModelRecord], baselines_only: bool = False
) -> tuple[EvalParams, Evaluation]:
    """The evaluation of ``doc`` with ``models``' predictions in place of the stored ones; nothing is planned.
    ``baselines_only``: no model is needed, the untrained baselines alone rank the attempts."""
    if not baselines_only:
        check_models(models)
    try:
        params = EvalParams(**doc["params"])
        skipped = [Skipped(**s) for s in doc.get("skipped", [])]
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"the outcomes' params or skipped list is not one retamp evaluate writes: {exc}"
        ) from None
    ranker = Ranker(store)
    runs = []
    for i, c in enumerate(doc["configurations"]):
        scene, candidates, attempts, orders = _stored_run(i, c)
        predictions = predictions_of(ranker, models, scene, candidates)
        runs.append(ConfigurationRun(scene, candidates, c["space_size"], attempts, predictions, orders,
                                     c.get("planning_s", 0.0)))
    return params, Evaluation(runs, skipped)


def _stored_run(
    i: int, c: Any
) -> tuple[SceneConfig, list[Sequence], list[list[Attempt]], list[NDArray[np.int64]]]:
    """Configuration ``i`` of an outcomes file, checked: a hand-edited entry is named, not a stack trace."""
    try:
        scene = SceneConfig.model_validate(c["scene"])
        candidates = [Sequence.model_validate(s) for s in c["candidates"]]
        attempts = attempts_from_json(c["attempts"])
        orders = [np.asarray(o, dtype=np.int64) for o in c["random_orders"]]
        int(c["space_size"])
    except (KeyError, TypeError, ValueError) as exc:
        what = f"missing key {exc}" if isinstance(exc, KeyError) else str(exc).splitlines()[0]
        raise InvalidInputError(
            f"configuration {i} of the outcomes file is not one retamp evaluate writes: {what}"
        ) from None
    n = len(candidates)
    if any(len(rep) != n for rep in attempts) or any(sorted(o.tolist()) != list(range(n)) for o in orders):
        raise InvalidInputError(
            f"configuration {i} of the outcomes file has {n} candidates, but a repeat's attempts or a random order "
            "does not match them one to one"
        )
    return scene, candidates, attempts, orders
