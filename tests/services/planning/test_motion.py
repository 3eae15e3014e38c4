"""``MotionQuery``: the search's deadline cuts every motion planner's own budget."""

from __future__ import annotations

import time

import numpy as np

from services.planning.motion import MotionQuery, densify, min_steps, min_steps_to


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


class _Wall:
    """A checker whose free space ends at joint 0 = 0.12, and that counts its calls."""

    def __init__(self) -> None:
        self.calls = 0

    def free(self, r: int, q: np.ndarray, t: float, *args: object, **kwargs: object) -> bool:
        self.calls += 1
        return bool(q[0] < 0.12)


def test_blocked_step_finds_the_first_blocked_move_and_checks_the_hint_first() -> None:
    wall = _Wall()
    query = MotionQuery(wall, 0, np.zeros(6), 0, np.ones((1, 6)), np.full(6, 0.05))  # type: ignore[arg-type]
    path = densify(np.array([np.zeros(6), np.full(6, 0.25)]), np.full(6, 0.05))
    assert query.blocked_step(path, 0) == 2  # the move from 0.10 to 0.15 crosses the wall
    assert not query.path_free(path, 0)
    assert query.path_free(path[:3], 0) is True
    wall.calls = 0
    assert query.blocked_step(path, 0, first=2) == 2
    assert wall.calls <= query.substeps
    assert query.blocked_step(path[:3], 0, first=4) is None


def test_min_steps_to_many_is_min_steps_to_each() -> None:
    rng = np.random.default_rng(4)
    vmax = np.array([0.05, 0.05, 0.06, 0.08, 0.08, 0.1])
    q_a = rng.uniform(-3, 3, 6)
    qs = np.concatenate([rng.uniform(-3, 3, (50, 6)), q_a[None], (q_a + vmax * 3)[None]])
    assert min_steps_to(q_a, qs, vmax).tolist() == [min_steps(q_a, q, vmax) for q in qs]
