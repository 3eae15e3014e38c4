"""ST-RRT* as a motion planner of the task planner: space-time queries on the compiled collision core."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from services.collision.kernels import Timeline, motion_valid, path_valid, state_valid
from services.collision.world import World
from services.kinematics.ur5e import JOINT_LIMITS
from services.planning.fast_checker import FastChecker
from services.planning.motion import MotionQuery, densify, min_steps
from services.planning.strrt import plan_strrt
from services.planning.strrt_params import StrrtParams

Array = NDArray[np.float64]

DEFAULT_PARAMS = StrrtParams(
    grid_aligned=True, max_iterations=3000, improve_iterations=150, time_budget_s=math.inf, range=10.0,
    max_nodes=50_000,
)
"""Integer-time states, so the grid trajectory is exactly the path that was checked; edges of at most 10
steps, so that no motion check spans a long stretch of the other robots' motion and extensions into narrow
passages (a shelf level) are not rejected whole. Budgets in iterations, not seconds, so that a seeded plan
is the same on a loaded machine: up to 3000 iterations to a first solution (on sampled scenes of the four
families 99 % of the first solutions came within 2400, the slowest at 3200), then 150 to improve it (an
iteration after a solution rewires the goal tree and costs 3-4 times one before; 150 shortened the motions
of sampled random and conveyor scenes by ~28 % over none, 500 by little more). Only the search's deadline
cuts a query short."""
SHORTCUT_TRIES = 8
"""Straight moves to a goal tried from the nodes of a solved path, earliest arrival first."""
_LOWER = np.ascontiguousarray(JOINT_LIMITS[:, 0])
_UPPER = np.ascontiguousarray(JOINT_LIMITS[:, 1])


class StrrtMotionPlanner:
    """Plans each query with ST-RRT*; query ``i`` of a planner seeded ``s`` uses seed ``s·10⁶ + i``."""

    def __init__(self, params: StrrtParams = DEFAULT_PARAMS, seed: int = 0) -> None:
        self.params = params
        self.seed = seed
        self._count = itertools.count()

    def __call__(self, query: MotionQuery) -> Array | None:
        checker = query.checker
        if not isinstance(checker, FastChecker):
            raise TypeError("the ST-RRT* planner needs the compiled collision checker (FastChecker)")
        seed = self.seed * 1_000_000 + next(self._count)
        with checker.configured(query.r, query.held, query.rel, query.ignore, query.allow_support) as world:
            direct = _straight_at_full_speed(query, world, checker.timeline)
            if direct is not None:
                return direct
            params = replace(self.params, time_budget_s=query.seconds_left(self.params.time_budget_s))
            result = plan_strrt(
                query.q_start, float(query.t_start), query.goals, query.vmax, _LOWER, _UPPER,
                state_valid, motion_valid, world, query.r, checker.timeline, params, seed=seed,
            )
            if not result.solved:
                return None
            grid = np.asarray(result.grid(int(query.t_start)))
            grid[0] = query.q_start
            grid[-1] = query.goals[result.goal_index]
            return _shortcut_to_goal(grid, result.path, query, world, checker.timeline)


def _shortcut_to_goal(grid: Array, nodes: Array, query: MotionQuery, world: World, timeline: Timeline) -> Array:
    """``grid`` with its tail after one of its tree nodes replaced by the straight move to a goal at full speed,
    where that is free and arrives sooner; of the (node, goal) pairs, the earliest free arrival is taken.

    ST-RRT*'s improving iterations shorten the arrival by sampling; from a state of the path, no path arrives
    sooner than the straight move at full speed, so a handful of compiled checks of those moves can still
    shorten what sampling left (the tail starts at the path's own grid state, which is checked with it).
    """
    t0 = int(query.t_start)
    arrival = t0 + grid.shape[0] - 1
    candidates: list[tuple[int, int, int]] = []
    for row in nodes[:-1]:
        t = int(round(float(row[-1])))
        q = row[:-1]
        for g, goal in enumerate(query.goals):
            steps = min_steps(q, goal, query.vmax)
            if t + steps < arrival:
                candidates.append((t + steps, t, g))
    for _, t, g in sorted(candidates)[:SHORTCUT_TRIES]:
        i = t - t0
        tail = np.ascontiguousarray(densify(np.array([grid[i], query.goals[g]]), query.vmax))
        if path_valid(world, query.r, tail, float(t), timeline):
            return np.concatenate([grid[:i], tail])
    return grid


def _straight_at_full_speed(query: MotionQuery, world: World, timeline: Timeline) -> Array | None:
    """The straight joint-space move to the nearest goal at full speed, when it is free: no plan arrives sooner."""
    q0, t0 = query.q_start, int(query.t_start)
    order = np.argsort([float(np.max(np.abs(g - q0) / query.vmax)) for g in query.goals])
    goal = query.goals[int(order[0])]
    path = np.ascontiguousarray(densify(np.array([q0, goal]), query.vmax))
    return path if path_valid(world, query.r, path, float(t0), timeline) else None
