"""The ranking baselines a learned model has to beat: the makespan proxies on their own, untrained.

``span`` (:mod:`services.learning.derived`) replays a sequence with straight tool moves at unit speed and
no collisions; ``jspan`` (:mod:`services.learning.joint_replay`) is the task planner's own timing of it with
straight, unobstructed joint moves; the waiting replay's order is by its blocked moves (the arms'
interference), fewer first, then by its makespan ``wspan``. Ordering candidates by any of them needs no training.
The evaluation ranks with all three beside every model, so a report says how much the network adds to the
geometry it is given.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from schemas import SceneConfig, Sequence
from services.learning.features import columns, encode

BASELINE = "baseline-span"
"""The name the ``span`` baseline's predictions go by, beside model versions."""
JOINT_BASELINE = "baseline-jspan"
"""The name the joint replay's predictions go by."""
WAITING_BASELINE = "baseline-wspan"
"""The name the waiting replay's predictions go by."""

_SPAN = columns(False, True).index("span")


def span_proxy(scene: SceneConfig, sequences: Iterable[Sequence]) -> np.ndarray:
    """The ``span`` column of each sequence (metres of tool travel; the same on every task row)."""
    features = encode(scene, sequences, unified=False, with_derived=True, checked=True)
    return features.x[:, 0, _SPAN].astype(np.float64)


def jspan_proxy(scene: SceneConfig, sequences: Iterable[Sequence]) -> np.ndarray:
    """The joint replay's makespan of each sequence (steps); one it finds no way for counts as twice the
    slowest it timed, so it is ranked last."""
    from services.learning.joint_replay import joint_columns

    cols = joint_columns(scene, sequences).astype(np.float64)
    failed = cols[:, 1] > 0
    slowest = float(cols[~failed, 0].max()) if (~failed).any() else 1.0
    return np.where(failed, 2.0 * slowest, cols[:, 0])


def wspan_proxy(scene: SceneConfig, sequences: Iterable[Sequence]) -> np.ndarray:
    """A score ordering sequences by the waiting replay's blocked moves, then its makespan (each blocked move
    outweighs any makespan); one the replay finds no way for is ranked last."""
    from services.learning.joint_replay import joint_columns

    seqs = list(sequences)
    waiting = joint_columns(scene, seqs, waits=True).astype(np.float64)
    failed = joint_columns(scene, seqs)[:, 1] > 0
    slowest = float(waiting[~failed, 0].max()) if (~failed).any() else 1.0
    score = waiting[:, 1] * (slowest + 1.0) + waiting[:, 0]
    worst = float(score[~failed].max()) if (~failed).any() else 1.0
    return np.where(failed, 2.0 * worst, score)


@dataclass(frozen=True)
class Baseline:
    """One untrained order: the name its predictions go by, its key in ``summary.json``, its report label."""

    name: str
    key: str
    label: str
    proxy: Callable[[SceneConfig, Iterable[Sequence]], np.ndarray]


BASELINES: tuple[Baseline, ...] = (
    Baseline(BASELINE, "baseline", "`span` proxy", span_proxy),
    Baseline(JOINT_BASELINE, "joint_baseline", "`jspan` joint replay", jspan_proxy),
    Baseline(WAITING_BASELINE, "waiting_baseline", "`wspan` waiting replay", wspan_proxy),
)
"""Every baseline the evaluation ranks with, in report order."""
