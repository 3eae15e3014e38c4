"""The ranking baseline a learned model has to beat: the derived makespan proxy ``span`` on its own.

``span`` (:mod:`services.learning.derived`) replays a sequence with straight tool moves at unit speed and
no collisions; ordering candidates by it needs no training. The evaluation ranks with it beside every
model, so a report says how much the network adds to the geometry it is given.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from schemas import SceneConfig, Sequence
from services.learning.features import columns, encode

BASELINE = "baseline-span"
"""The name the baseline's predictions go by, beside model versions."""

_SPAN = columns(False, True).index("span")


def span_proxy(scene: SceneConfig, sequences: Iterable[Sequence]) -> np.ndarray:
    """The ``span`` column of each sequence (metres of tool travel; the same on every task row)."""
    features = encode(scene, sequences, unified=False, with_derived=True, checked=True)
    return features.x[:, 0, _SPAN].astype(np.float64)
