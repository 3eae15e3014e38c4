"""The baseline motion planner: OMPL RRTConnect in joint space, then timing on the grid with waits.

The path is planned against the static world only; it is then walked at full speed on the time grid, and
wherever a robot planned earlier is in the way the robot waits at its last free state. A robot that would be
hit while waiting, or waits longer than ``max_wait`` steps, fails.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from services.kinematics.ur5e import JOINT_LIMITS
from services.planning.motion import MotionQuery, densify

Array = NDArray[np.float64]
ou.setLogLevel(ou.LogLevel.LOG_WARN)
_seeded = False


def seed_ompl(seed: int) -> None:
    """Seed OMPL's random numbers; OMPL takes a seed only before its first sampler, so later calls do nothing."""
    global _seeded
    if not _seeded:
        ou.RNG.setSeed(seed + 1)
        _seeded = True


@dataclass(frozen=True)
class OmplParams:
    budget_s: float = 1.0
    resolution_rad: float = 0.02
    """Longest joint move between two checked states of a path segment."""
    max_wait: int = 150
    simplify: bool = True


def _space() -> ob.RealVectorStateSpace:
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    for j in range(6):
        bounds.setLow(j, float(JOINT_LIMITS[j, 0]))
        bounds.setHigh(j, float(JOINT_LIMITS[j, 1]))
    space.setBounds(bounds)
    return space


def _path_rrtconnect(query: MotionQuery, goal: Array, params: OmplParams) -> Array | None:
    """A joint-space path from the query's start to ``goal`` valid against the static world, or ``None``."""
    space = _space()
    ss = og.SimpleSetup(space)

    def valid(state: object) -> bool:
        q = np.array([state[i] for i in range(6)])  # type: ignore[index]
        return query.static_free(q)

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(params.resolution_rad / space.getMaximumExtent())
    start, target = space.allocState(), space.allocState()
    for j in range(6):
        start[j] = float(query.q_start[j])
        target[j] = float(goal[j])
    ss.setStartAndGoalStates(start, target)
    ss.setPlanner(og.RRTConnect(si))
    solved = ss.solve(query.seconds_left(params.budget_s))
    if not solved or not ss.haveExactSolutionPath():
        return None
    if params.simplify:
        ss.simplifySolution(min(0.2, params.budget_s / 4))
    path = ss.getSolutionPath()
    out = np.array([[path.getState(i)[j] for j in range(6)] for i in range(path.getStateCount())])
    out[0], out[-1] = query.q_start, goal
    return out


def _timed(query: MotionQuery, waypoints: Array, params: OmplParams) -> Array | None:
    """Walk ``waypoints`` at full speed from ``query.t_start``, waiting where a planned robot is in the way."""
    grid = densify(waypoints, query.vmax)
    out = [grid[0]]
    t = query.t_start
    i = 0
    waited = 0
    while i < grid.shape[0] - 1:
        nxt = grid[i + 1]
        if query.free_motion(out[-1], nxt, t):
            out.append(nxt)
            i += 1
        elif waited < params.max_wait and query.free_motion(out[-1], out[-1], t):
            out.append(out[-1])
            waited += 1
        else:
            return None
        t += 1
    return np.array(out)


def plan_ompl(query: MotionQuery, params: OmplParams | None = None) -> Array | None:
    """A grid path (n, 6) from ``query.q_start`` at ``query.t_start`` to one of ``query.goals``, or ``None``."""
    params = params or OmplParams()
    if not query.free(query.q_start, query.t_start):
        return None
    order = np.argsort([float(np.max(np.abs(g - query.q_start) / query.vmax)) for g in query.goals])
    for gi in order:
        goal = query.goals[int(gi)]
        if not query.static_free(goal):
            continue
        straight = np.array([query.q_start, goal])
        if query.static_segment_free(query.q_start, goal, params.resolution_rad):
            waypoints = straight
        else:
            found = _path_rrtconnect(query, goal, params)
            if found is None:
                continue
            waypoints = found
        timed = _timed(query, waypoints, params)
        if timed is not None:
            return timed
    return None
