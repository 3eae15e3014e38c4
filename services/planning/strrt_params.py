"""Parameters of the ST-RRT* planner (``services.planning.strrt``); importing this compiles nothing.

The algorithm's parameters default to OMPL's ``STRRTstar`` (``STRRTstar.h``, ``SpaceTimeStateSpace``):
range unlimited (OMPL's ``SelfConfig`` derives it from the space's maximum extent, which is infinite for a
space-time space), batch size 512, initial time-bound factor 2.0, time-bound factor increase 2.0, k-nearest
rewiring of the goal tree with rewire factor 1.1, optimum-approximation factor 1.0, one goal state per 4
goal-tree states, uniform sampling over the grown time region, 10 tries of the conditional sampler, time
weight 0.5 in the space-time distance. OMPL leaves termination to the caller's termination condition; the
termination fields below (budget, iterations, grid optimum, stall) are this project's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class StrrtParams:
    """Settings of one ST-RRT* query. Times are in grid steps, distances in the space-time metric (steps)."""

    range: float = math.inf
    """Longest extension, in the space-time distance ``(1-w)·d_q + w·|Δt|`` (steps); ``inf`` as in OMPL."""
    batch_size: int = 512
    """Samples in the first batch before the time bound grows (OMPL ``batchSize``)."""
    initial_time_bound_factor: float = 2.0
    """First time bound: ``t_start + factor · (t_lb − t_start)`` (OMPL ``initialTimeBoundFactor``)."""
    time_bound_factor_increase: float = 2.0
    """Growth of the time-bound factor after a batch without solution (OMPL ``timeBoundFactorIncrease``)."""
    rewire: bool = True
    """Rewire the goal tree with k-nearest neighbours (OMPL's default ``KNEAREST``); ``False`` is ``OFF``."""
    rewire_factor: float = 1.1
    """``k = ceil(rewire_factor · e · (1 + 1/dim) · log(n + 1))`` with ``dim`` = joints + 1 (OMPL)."""
    optimum_approx_factor: float = 1.0
    """After a solution at ``t_sol`` the bound becomes ``t_lb + factor · (t_sol − t_lb)``; in (0, 1] (OMPL)."""
    goal_state_sample_ratio: int = 4
    """A new goal state is sampled when goal states < goal-tree states / ratio (OMPL)."""
    sample_uniform_for_unbounded_time: bool = True
    """After the first batch, sample the old region with probability ``0.5 / increase`` (OMPL)."""
    max_sample_tries: int = 10
    """Tries of the conditional sampler before a goal sample is forced (OMPL ``maxTries_``)."""
    time_weight: float = 0.5
    """Weight of ``|Δt|`` in the space-time distance (OMPL ``timeWeight``); in [0, 1]."""
    informed: bool = True
    """Draw q from the joint box of states that can lie on a path within the bound (not in OMPL)."""
    goal_bias: float = 0.0
    """Probability that the sampler takes q from the goal configurations (not in OMPL; 0 disables)."""
    grid_aligned: bool = False
    """Give every state an integer time (not in OMPL): the path's waypoints lie on the time grid, so its
    grid resampling is the path itself and what was checked is exactly what ``to_grid`` returns. With
    float times a grid step may cut a corner of the path by up to ``vmax / 2``."""
    max_iterations: int = 20_000
    """Iterations of the main loop (one tree extension + connection attempt each)."""
    improve_iterations: int | None = None
    """Once solved, stop after this many more iterations (``None``: only the other conditions stop it). The
    iteration counts, unlike the wall-clock budgets, keep a seeded query's result the same on a loaded
    machine."""
    time_budget_s: float = 1.0
    """Wall-clock budget of one query (checked between chunks of iterations)."""
    improve_budget_s: float = math.inf
    """Once solved, stop after this much more wall-clock time spent improving the arrival (``inf``: only the
    other conditions stop the search). Lets a query search long for a first solution in a narrow passage
    without spending as long polishing an easy one."""
    stop_at_grid_optimum: bool = True
    """Stop once ``ceil(t_sol) == ceil(t_lb)``: no better arrival exists on the integer time grid."""
    stall_iterations: int = 1000
    """Stop after this many iterations without improvement once solved (0: never)."""
    initial_capacity: int = 2048
    """Nodes preallocated per tree; doubled as needed up to ``max_nodes``."""
    max_nodes: int = 200_000
    """Hard limit on nodes per tree."""

    def __post_init__(self) -> None:
        checks = {
            "range": self.range > 0.0,
            "batch_size": self.batch_size >= 1,
            "initial_time_bound_factor": self.initial_time_bound_factor > 1.0,
            "time_bound_factor_increase": self.time_bound_factor_increase > 1.0,
            "rewire_factor": self.rewire_factor > 1.0,
            "optimum_approx_factor": 0.0 < self.optimum_approx_factor <= 1.0,
            "goal_state_sample_ratio": self.goal_state_sample_ratio >= 1,
            "max_sample_tries": self.max_sample_tries >= 1,
            "time_weight": 0.0 <= self.time_weight <= 1.0,
            "goal_bias": 0.0 <= self.goal_bias <= 1.0,
            "max_iterations": self.max_iterations >= 0,
            "improve_iterations": self.improve_iterations is None or self.improve_iterations >= 0,
            "time_budget_s": self.time_budget_s >= 0.0,
            "improve_budget_s": self.improve_budget_s >= 0.0,
            "stall_iterations": self.stall_iterations >= 0,
            "initial_capacity": self.initial_capacity >= 16,
            "max_nodes": self.max_nodes >= self.initial_capacity,
        }
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"invalid StrrtParams: {', '.join(bad)}")
