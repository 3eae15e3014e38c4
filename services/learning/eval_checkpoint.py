"""``outcomes.partial.json``: the held-out configurations an evaluation has planned so far, so that the same
command run again after an interruption (Ctrl-C, a stopped machine) goes on where it stopped.

Planning is nearly all of an evaluation's cost (hours for ten repeats of five configurations) and each
configuration's attempts are final once planned, so every configuration is written here as it completes,
in the held-out order. A resumed run takes the stored configurations in place of planning them, as long as
the held-out scenes are still the same ones in the same order (the index may have grown since: a scene it
now holds is no longer held out, and everything from there on is planned again). The file is removed when
the evaluation's report is written.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from itertools import chain
from pathlib import Path
from typing import Any

from retamp.errors import InvalidInputError
from schemas import Sequence
from services.dataset.fsutil import write_durable
from services.learning.eval_outcomes import attempts_from_json, attempts_to_json
from services.learning.evaluation import EvalParams, SceneJob, SceneOutcome, Skipped
from services.learning.jsonable import json_safe

FILE = "outcomes.partial.json"
INDEPENDENT = ("workers",)
"""Parameters a resumed run may change: the outcome is the same for any of their values."""


def _planning(params: EvalParams) -> dict[str, Any]:
    return {k: v for k, v in params.__dict__.items() if k not in INDEPENDENT}


class Checkpoint:
    """The partial outcomes of one evaluation in ``folder``; :meth:`open` reads what an earlier run stored."""

    def __init__(self, path: Path, params: EvalParams, stored: list[dict[str, Any]], wall_s: float) -> None:
        self.path = path
        self.params = params
        self._stored = stored
        self._kept: list[dict[str, Any]] = []
        self.previous_wall_s = wall_s
        """Wall time of the earlier runs until their last stored configuration, added to this one's."""
        self._started = time.perf_counter()
        self.resumed = 0
        """Configurations (kept or skipped) taken from the file instead of planned."""

    @classmethod
    def open(cls, folder: Path, params: EvalParams) -> Checkpoint:
        """The checkpoint of ``folder``; refused when the stored one was planned with other parameters (it
        is kept: the planning it holds is not thrown away by a changed option)."""
        path = folder / FILE
        if not path.is_file():
            return cls(path, params, [], 0.0)
        try:
            doc = json.loads(path.read_text())
            stored, planned, wall_s = list(doc["outcomes"]), dict(doc["params"]), float(doc["wall_s"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"{path} is not a partial evaluation retamp evaluate wrote ({exc}); delete it to start afresh"
            ) from None
        asked = _planning(params)
        planned = {k: v for k, v in planned.items() if k not in INDEPENDENT}
        differing = sorted(k for k in planned.keys() | asked.keys() if planned.get(k) != asked.get(k))
        if differing:
            listed = ", ".join(f"{k}={planned.get(k)!r}" for k in differing)
            raise InvalidInputError(
                f"{path} holds a partial evaluation planned with {listed}; run the same command to go on with it, "
                "or give another --out (or delete the file) to start afresh"
            )
        return cls(path, params, stored, wall_s)

    @property
    def stored(self) -> int:
        """Configurations (kept or skipped) an earlier run stored."""
        return len(self._stored)

    def outcomes(
        self, jobs: Iterator[SceneJob], plan: Callable[[Iterator[SceneJob]], Iterator[SceneOutcome]],
        tick: Callable[[], None],
    ) -> Iterator[SceneOutcome]:
        """Each job's outcome in job order: the stored ones while they match the jobs' scenes (``tick``
        counted once per stored attempt), then ``plan`` of the rest, each written here as it comes."""
        for entry in self._stored:
            job = next(jobs, None)
            if job is None:
                return
            if entry.get("index") != job.index or entry.get("configuration_id") != job.scene.content_hash():
                jobs = chain([job], jobs)
                break
            outcome = _outcome(job, entry, self.path)
            self._kept.append(entry)
            self.resumed += 1
            for _ in range(sum(len(rep) for rep in outcome.attempts)):
                tick()
            yield outcome
        for outcome in plan(jobs):
            self._kept.append(_entry(outcome))
            wall_s = self.previous_wall_s + time.perf_counter() - self._started
            write_durable(self.path, (json.dumps(json_safe({
                "params": _planning(self.params), "wall_s": wall_s, "outcomes": self._kept,
            })) + "\n").encode())
            yield outcome

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)


def _entry(outcome: SceneOutcome) -> dict[str, Any]:
    return {
        "index": outcome.job.index,
        "configuration_id": outcome.job.scene.content_hash(),
        "candidates": [c.model_dump(mode="json") for c in outcome.candidates],
        "space_size": outcome.space_size,
        "attempts": attempts_to_json(outcome.attempts),
        "planning_s": outcome.planning_s,
        "skipped": None if outcome.skipped is None else outcome.skipped.__dict__,
    }


def _outcome(job: SceneJob, entry: dict[str, Any], path: Path) -> SceneOutcome:
    try:
        return SceneOutcome(
            job,
            [Sequence.model_validate(c) for c in entry["candidates"]],
            int(entry["space_size"]),
            attempts_from_json(entry["attempts"]),
            float(entry["planning_s"]),
            None if entry.get("skipped") is None else Skipped(**entry["skipped"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"configuration {job.index} of {path} is not one retamp evaluate writes ({exc}); delete the file to "
            "start afresh"
        ) from None
