"""``MotionQuery``: the search's deadline cuts every motion planner's own budget."""

from __future__ import annotations

import time

import numpy as np

from services.planning.motion import MotionQuery, densify


def _query(deadline: float | None) -> MotionQuery:
    return MotionQuery(None, 0, np.zeros(6), 0, np.ones((1, 6)), np.full(6, 0.05), deadline=deadline)  # type: ignore[arg-type]


def test_seconds_left_is_the_budget_without_a_deadline_and_never_past_it() -> None:
    assert _query(None).seconds_left(1.5) == 1.5
    assert _query(time.perf_counter() - 1.0).seconds_left(1.5) == 0.0
    left = _query(time.perf_counter() + 0.5).seconds_left(1.5)
    assert 0.0 < left <= 0.5
    assert _query(time.perf_counter() + 100.0).seconds_left(1.5) == 1.5


def test_densify_moves_at_most_vmax_per_step() -> None:
    path = densify(np.array([np.zeros(6), np.full(6, 0.26)]), np.full(6, 0.05))
    assert path.shape[0] == 7
    assert float(np.max(np.abs(np.diff(path, axis=0)))) <= 0.05 + 1e-12
