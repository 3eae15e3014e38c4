"""ST-RRT*: free space, static and moving joint-space obstacles, limits, determinism, infeasible goals."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from numba import njit

from services.planning.strrt import StrrtParams, StrrtResult, plan_strrt, to_grid

D = 6
VMAX = 0.05
LO = np.full(D, -2.0 * np.pi)
HI = np.full(D, 2.0 * np.pi)
TIMELINE = np.zeros(1)
INF = math.inf


# Obstacles are boxes in (q0, q1, t): rows [q0_lo, q0_hi, q1_lo, q1_hi, t_lo, t_hi]; ±inf for unbounded.


@njit(cache=True)
def _slab(s0: float, s1: float, x0: float, dx: float, lo: float, hi: float) -> tuple[float, float]:
    if abs(dx) < 1e-15:
        if x0 < lo or x0 > hi:
            return 1.0, 0.0
        return s0, s1
    a = (lo - x0) / dx
    b = (hi - x0) / dx
    if a > b:
        a, b = b, a
    return max(s0, a), min(s1, b)


@njit(cache=True)
def box_state_valid(world, r, q, t, timeline):  # type: ignore[no-untyped-def]
    for k in range(world.shape[0]):
        w = world[k]
        if w[0] <= q[0] <= w[1] and w[2] <= q[1] <= w[3] and w[4] <= t <= w[5]:
            return False
    return True


@njit(cache=True)
def box_motion_valid(world, r, qa, ta, qb, tb, timeline):  # type: ignore[no-untyped-def]
    """Exact: the straight segment in (q0, q1, t) misses every box."""
    for k in range(world.shape[0]):
        w = world[k]
        s0, s1 = _slab(0.0, 1.0, qa[0], qb[0] - qa[0], w[0], w[1])
        s0, s1 = _slab(s0, s1, qa[1], qb[1] - qa[1], w[2], w[3])
        s0, s1 = _slab(s0, s1, ta, tb - ta, w[4], w[5])
        if s0 <= s1:
            return False
    return True


FREE = np.zeros((0, 6))
STATIC = np.array([[-0.3, 0.3, -0.5, 0.5, -INF, INF]])
MOVING = np.array([[-0.2, 0.2, -INF, INF, 0.0, 60.0]])
Q_LEFT = np.array([-1.0, 0.0, 0.3, -0.2, 0.5, 0.0])
Q_RIGHT = np.array([1.0, 0.0, 0.3, -0.2, 0.5, 0.0])


def plan(q_start, t_start, goals, world, params=None, **kw) -> StrrtResult:  # type: ignore[no-untyped-def]
    return plan_strrt(
        q_start, t_start, goals, VMAX, LO, HI, box_state_valid, box_motion_valid, world, 0, TIMELINE,
        params or StrrtParams(), **kw,
    )  # fmt: skip


def assert_velocity(path: np.ndarray, grid: np.ndarray) -> None:
    dq = np.abs(np.diff(path[:, :D], axis=0))
    dt = np.diff(path[:, D])
    assert np.all(dt > 0.0)
    assert np.all(dq <= VMAX * dt[:, None] + 1e-9)
    assert np.all(np.abs(np.diff(grid, axis=0)) <= VMAX + 1e-9)


def assert_valid(world: np.ndarray, path: np.ndarray, grid: np.ndarray, t0: int, substeps: int = 1) -> None:
    for k in range(path.shape[0]):
        assert box_state_valid(world, 0, path[k, :D], path[k, D], TIMELINE)
    for k in range(path.shape[0] - 1):
        assert box_motion_valid(world, 0, path[k, :D], path[k, D], path[k + 1, :D], path[k + 1, D], TIMELINE)
    times = np.arange(t0, t0 + grid.shape[0] - 1 + 1e-12, 1.0 / substeps)
    fine = np.stack([np.interp(times, t0 + np.arange(grid.shape[0]), grid[:, j]) for j in range(D)], axis=1)
    for k in range(times.shape[0]):
        assert box_state_valid(world, 0, np.ascontiguousarray(fine[k]), times[k], TIMELINE), times[k]


def lower_bound(q_start: np.ndarray, q_goal: np.ndarray, t_start: float = 0.0) -> float:
    return t_start + float(np.max(np.abs(q_goal - q_start)) / VMAX)


@pytest.mark.parametrize("seed", range(5))
def test_free_space_arrives_near_the_lower_bound(seed: int) -> None:
    rng = np.random.default_rng(seed)
    qs, qg = rng.uniform(-np.pi, np.pi, D), rng.uniform(-np.pi, np.pi, D)
    res = plan(qs, 0.0, qg, FREE, seed=seed)
    t_min = lower_bound(qs, qg)
    assert res.solved and res.stats.status == "converged"
    assert res.stats.lower_bound == pytest.approx(t_min)
    assert t_min - 1e-9 <= res.arrival_time <= 1.1 * t_min
    assert np.allclose(res.path[0, :D], qs) and res.path[0, D] == 0.0
    assert np.allclose(res.path[-1, :D], qg)
    grid = res.grid(0)
    assert grid.shape[0] == math.ceil(res.arrival_time - 1e-9) + 1
    assert np.allclose(grid[-1], qg) and np.allclose(grid[0], qs)
    assert_velocity(res.path, grid)


def test_static_obstacle_is_avoided() -> None:
    res = plan(Q_LEFT, 0.0, Q_RIGHT, STATIC, seed=1)
    assert res.solved
    grid = res.grid(0)
    assert_valid(STATIC, res.path, grid, 0)
    assert_velocity(res.path, grid)
    assert np.max(np.abs(res.path[:, 1])) > 0.5  # it went around in q1
    assert res.arrival_time <= 1.2 * lower_bound(Q_LEFT, Q_RIGHT)


def test_moving_obstacle_forces_a_later_arrival() -> None:
    res = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, seed=2)
    assert res.solved
    # q0 must stay below −0.2 until t = 60, then cover 1.2 rad at 0.05 rad/step
    assert res.arrival_time >= 84.0 - 1e-6
    assert res.arrival_time <= 84.0 * 1.15
    grid = res.grid(0)
    assert_valid(MOVING, res.path, grid, 0, substeps=4)
    assert_velocity(res.path, grid)


def test_seeded_determinism() -> None:
    params = StrrtParams(max_iterations=4000, time_budget_s=60.0, stop_at_grid_optimum=False, stall_iterations=0)
    a = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, params, seed=7)
    b = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, params, seed=7)
    c = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, params, seed=8)
    assert a.solved and a.stats.iterations == b.stats.iterations == 4000
    assert np.array_equal(a.path, b.path)
    untimed = {"compute_time_s": 0.0, "first_solution_s": 0.0}
    assert a.stats._replace(**untimed) == b.stats._replace(**untimed)
    assert not np.array_equal(a.path, c.path)


def test_improve_budget_stops_the_search_soon_after_the_first_solution() -> None:
    common = {"max_iterations": 4000, "time_budget_s": 60.0, "stop_at_grid_optimum": False, "stall_iterations": 0}
    full = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, StrrtParams(**common), seed=7)
    first = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, StrrtParams(improve_budget_s=0.0, **common), seed=7)
    assert full.solved and first.solved
    assert full.stats.iterations == 4000 > first.stats.iterations
    assert first.stats.status == "timeout"
    assert first.stats.first_solution_s <= first.stats.compute_time_s
    assert first.arrival_time >= full.arrival_time


def test_improve_iterations_count_from_the_first_solution() -> None:
    common = {"max_iterations": 4000, "time_budget_s": 60.0, "stop_at_grid_optimum": False, "stall_iterations": 0}
    first = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, StrrtParams(improve_iterations=0, **common), seed=7)
    more = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, StrrtParams(improve_iterations=300, **common), seed=7)
    assert first.solved and more.solved
    assert first.stats.iterations == first.stats.first_solution_iterations > 0
    assert more.stats.first_solution_iterations == first.stats.first_solution_iterations
    assert more.stats.iterations == first.stats.iterations + 300
    assert more.stats.status == first.stats.status == "max_iterations"
    assert more.arrival_time <= first.arrival_time


def test_goal_inside_a_permanent_obstacle_fails_within_the_budget() -> None:
    goal = Q_RIGHT.copy()
    goal[:2] = 0.0
    t0 = time.perf_counter()
    res = plan(Q_LEFT, 0.0, goal, STATIC, StrrtParams(time_budget_s=0.3), seed=0)
    elapsed = time.perf_counter() - t0
    assert not res.solved
    assert res.stats.status in ("timeout", "max_iterations")
    assert res.path.shape == (0, D + 1) and res.goal_index == -1 and math.isinf(res.arrival_time)
    assert elapsed < 1.5


def test_start_time_goal_window_and_several_goals() -> None:
    far = Q_RIGHT + np.array([1.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    res = plan(Q_LEFT, 10.0, np.stack([far, Q_RIGHT]), FREE, t_goal_min=70.0, seed=3)
    assert res.solved and res.goal_index == 1
    assert res.path[0, D] == 10.0
    assert 70.0 - 1e-9 <= res.arrival_time <= 71.0
    assert res.stats.lower_bound == pytest.approx(70.0)
    grid = res.grid(10)
    assert np.allclose(grid[-1], Q_RIGHT)
    assert_velocity(res.path, grid)


def test_horizon_before_the_lower_bound_is_infeasible() -> None:
    res = plan(Q_LEFT, 0.0, Q_RIGHT, FREE, t_max=30.0)
    assert not res.solved and res.stats.status == "no_goal_time"


def test_horizon_bounds_the_arrival() -> None:
    res = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, t_max=100.0, seed=4)
    assert res.solved and 84.0 - 1e-6 <= res.arrival_time <= 100.0
    res = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, StrrtParams(time_budget_s=0.2), t_max=80.0, seed=4)
    assert not res.solved


def test_invalid_start() -> None:
    start = Q_LEFT.copy()
    start[:2] = 0.0
    res = plan(start, 0.0, Q_RIGHT, STATIC)
    assert not res.solved and res.stats.status == "invalid_start"


def test_goals_outside_the_joint_limits_are_ignored() -> None:
    outside = Q_RIGHT.copy()
    outside[2] = 7.0
    res = plan(Q_LEFT, 0.0, np.stack([outside, Q_RIGHT]), FREE, seed=1)
    assert res.solved and res.goal_index == 1
    res = plan(Q_LEFT, 0.0, outside, FREE)
    assert not res.solved and res.stats.status == "no_goal_time"


def test_already_at_the_goal() -> None:
    res = plan(Q_LEFT, 5.0, Q_LEFT, FREE)
    assert res.solved and res.arrival_time == 5.0 and res.path.shape == (1, D + 1)


def test_finite_range_and_no_rewiring() -> None:
    for params in (StrrtParams(range=5.0), StrrtParams(rewire=False), StrrtParams(informed=False, goal_bias=0.1)):
        res = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, params, seed=5)
        assert res.solved
        assert_valid(MOVING, res.path, res.grid(0), 0, substeps=4)
        assert_velocity(res.path, res.grid(0))


def test_capacity_grows() -> None:
    params = StrrtParams(initial_capacity=16, max_iterations=8000, time_budget_s=30.0)
    res = plan(Q_LEFT, 0.0, Q_RIGHT, MOVING, params, seed=6)
    assert res.solved and res.stats.start_tree_size + res.stats.goal_tree_size > 32
    assert_velocity(res.path, res.grid(0))


def test_to_grid_holds_before_and_after() -> None:
    path = np.zeros((2, D + 1))
    path[0, D], path[1, D] = 2.5, 4.2
    path[1, 0] = 0.05 * 1.7
    grid = to_grid(path, 0)
    assert grid.shape == (6, D)
    assert np.all(grid[:3, 0] == 0.0) and grid[-1, 0] == pytest.approx(0.085)
    assert np.all(np.abs(np.diff(grid, axis=0)) <= 0.05 + 1e-12)


def test_invalid_params() -> None:
    with pytest.raises(ValueError, match="optimum_approx_factor"):
        StrrtParams(optimum_approx_factor=0.0)


@pytest.mark.parametrize("world", [STATIC, MOVING], ids=["static", "moving"])
def test_grid_aligned_path_is_its_own_grid(world: np.ndarray) -> None:
    for params in (StrrtParams(grid_aligned=True), StrrtParams(grid_aligned=True, range=7.0)):
        res = plan(Q_LEFT, 3.0, Q_RIGHT, world, params, seed=9)
        assert res.solved
        times = res.path[:, D]
        assert np.array_equal(times, np.round(times))
        grid = res.grid(3)
        assert np.allclose(grid[(times - 3).astype(int)], res.path[:, :D])
        for k in range(grid.shape[0] - 1):  # every grid step is a checked motion
            a, b = np.ascontiguousarray(grid[k]), np.ascontiguousarray(grid[k + 1])
            assert box_motion_valid(world, 0, a, 3.0 + k, b, 4.0 + k, TIMELINE)
        assert_velocity(res.path, grid)
