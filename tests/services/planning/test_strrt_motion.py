"""ST-RRT* as the task planner's motion planner: the straight shortcut to a goal from a node of its path."""

from __future__ import annotations

import numpy as np

from schemas.trajectory import NOT_HELD
from services.collision.kernels import path_valid
from services.planning.fast_checker import FastChecker
from services.planning.motion import MotionQuery, densify
from services.planning.strrt_motion import _shortcut_to_goal
from services.planning.tracks import PlanState
from services.scenes.sampling import sample

VMAX = np.full(6, 0.05)


def _setup() -> tuple[FastChecker, np.ndarray]:
    scene = sample("conveyor", 1003, robots=4, objects=3)
    checker = FastChecker(scene)
    checker.reset(PlanState.initial(np.array([r.home for r in scene.robots]), [NOT_HELD] * len(scene.robots)))
    return checker, np.array(scene.robots[0].home, dtype=np.float64)


def _detour(q0: np.ndarray, goal: np.ndarray, t0: int) -> tuple[np.ndarray, np.ndarray]:
    """A grid path q0 → a point off the line → goal, and its nodes as (q, t) rows."""
    mid = (q0 + goal) / 2 + np.array([0.0, -0.4, 0.4, 0.0, 0.0, 0.0])
    first, second = densify(np.array([q0, mid]), VMAX), densify(np.array([mid, goal]), VMAX)
    grid = np.concatenate([first, second[1:]])
    times = [t0, t0 + first.shape[0] - 1, t0 + grid.shape[0] - 1]
    nodes = np.array([[*q, t] for q, t in zip((q0, mid, goal), times, strict=True)])
    return grid, nodes


def test_a_free_straight_move_from_the_start_replaces_a_detour() -> None:
    checker, q0 = _setup()
    goal = q0 + np.array([0.3, 0.0, 0.0, 0.2, 0.0, 0.0])
    grid, nodes = _detour(q0, goal, 5)
    query = MotionQuery(checker, 0, q0, 5, goal[None, :], VMAX)
    with checker.configured(0, NOT_HELD, None, NOT_HELD, False) as world:
        assert path_valid(world, 0, np.ascontiguousarray(grid), 5.0, checker.timeline)
        short = _shortcut_to_goal(grid, nodes, query, world, checker.timeline)
        assert path_valid(world, 0, np.ascontiguousarray(short), 5.0, checker.timeline)
    assert short.shape[0] == densify(np.array([q0, goal]), VMAX).shape[0] < grid.shape[0]
    assert np.allclose(short[0], q0) and np.allclose(short[-1], goal)
    assert np.max(np.abs(np.diff(short, axis=0))) <= 0.05 + 1e-12


def test_a_path_that_arrives_as_soon_as_possible_is_kept() -> None:
    checker, q0 = _setup()
    goal = q0 + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    grid = densify(np.array([q0, goal]), VMAX)
    nodes = np.array([[*q0, 0.0], [*goal, float(grid.shape[0] - 1)]])
    query = MotionQuery(checker, 0, q0, 0, goal[None, :], VMAX)
    with checker.configured(0, NOT_HELD, None, NOT_HELD, False) as world:
        assert _shortcut_to_goal(grid, nodes, query, world, checker.timeline) is grid
