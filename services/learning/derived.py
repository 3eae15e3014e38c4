"""Derived columns: what a sequence asks of each robot, in metres of tool travel (appended after eq. 3.2).

Within one configuration every scene column of eq. 3.2 is the same for all candidates; what differs is who
does which task in which order. These columns replay a sequence on a coarse model of the task planner:
each robot's tool moves in straight lines at unit speed, from its start pose to the object, to the goal
(``pick``) or to the handover point (midway between the two bases, :data:`MEETING_RISE` above the higher
shoulder, as the planner places it); the two robots of a handover wait there for each other, then the
second carries the object to its goal; every robot ends at its home pose. A robot's *clock* is its travel
so far, waits included. The makespan proxy ``span`` is the latest clock after the return home.

==============  =====================================================================================
column          meaning (m; counts for ``k*`` and ``load_max``)
==============  =====================================================================================
d_reach         R₁'s travel from where it is to the object's start
d_carry         the object's start → goal (``pick``) or start → handover point (``handover``)
d_pass          R₂'s travel to the handover point plus handover point → goal; 0 for a ``pick``
k1, k2          tasks R₁ (R₂) did earlier in the sequence; k2 is 0 for a ``pick``
clock1, clock2  R₁'s (R₂'s) clock when this task is done; clock2 is 0 for a ``pick``
b1_start        distance from R₁'s base to the object's start
bp_goal         distance from the placing robot's base (R₂ of a handover) to the object's goal
span            the makespan proxy of the whole sequence (same on every row)
load_max        the most tasks any one robot does in the sequence (same on every row)
==============  =====================================================================================
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from schemas import SceneConfig
from services.kinematics.frames import ee_world_batch
from services.planning.task_plan import MEETING_RISE, SHOULDER_HEIGHT

DERIVED_COLUMNS: tuple[str, ...] = (
    "d_reach", "d_carry", "d_pass", "k1", "k2", "clock1", "clock2", "b1_start", "bp_goal", "span", "load_max",
)


def _points(scene: SceneConfig) -> tuple[NDArray[np.float64], int, int]:
    """Every place a tool goes: start and home tool positions, object starts and goals, handover points."""
    n_r, n_o = len(scene.robots), len(scene.objects)
    ends = [ee_world_batch(r, (r.start_q, r.home))[:, :3, 3] for r in scene.robots]
    starts = [e[0] for e in ends]
    homes = [e[1] for e in ends]
    bases = np.asarray([r.base.pos for r in scene.robots], dtype=np.float64)
    meets = []
    for a in range(n_r):
        for b in range(n_r):
            mid = (bases[a] + bases[b]) / 2.0
            mid[2] = max(bases[a][2], bases[b][2]) + SHOULDER_HEIGHT + MEETING_RISE
            meets.append(mid)
    pts = np.concatenate([
        np.asarray(starts).reshape(n_r, 3), np.asarray(homes).reshape(n_r, 3),
        np.asarray([o.start.pos for o in scene.objects], dtype=np.float64).reshape(n_o, 3),
        np.asarray([o.goal.pos for o in scene.objects], dtype=np.float64).reshape(n_o, 3),
        np.asarray(meets).reshape(n_r * n_r, 3),
    ])
    return pts, n_r, n_o


def derived(
    scene: SceneConfig, r1: NDArray[np.int64], r2: NDArray[np.int64], obj: NDArray[np.int64],
    padding: NDArray[np.bool_],
) -> NDArray[np.float32]:
    """B×T×len(DERIVED_COLUMNS) from B×T robot and object indices (``r2`` −1 for a ``pick``; anything on
    padded rows); zero on padded rows. Padded rows follow a sequence's tasks, as :func:`encode` lays them out."""
    B, T = padding.shape
    out = np.zeros((B, T, len(DERIVED_COLUMNS)), dtype=np.float32)
    if B == 0:
        return out
    pts, n_r, n_o = _points(scene)
    D = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    bases = np.asarray([r.base.pos for r in scene.robots], dtype=np.float64)
    starts_and_goals = pts[2 * n_r : 2 * n_r + 2 * n_o]  # the object rows of _points
    base_to = np.linalg.norm(bases[:, None, :] - starts_and_goals[None, :, :], axis=-1)  # R × 2O
    _replay(D, base_to, n_r, n_o, np.ascontiguousarray(r1, dtype=np.int64), np.ascontiguousarray(r2, dtype=np.int64),
            np.ascontiguousarray(obj, dtype=np.int64), np.ascontiguousarray(padding), out)
    return out


def warm_up() -> None:
    """Compile the replay kernel now (seconds on a machine's first start, then loaded from numba's cache), so a
    server's first ranking request does not pay for it."""
    from services.planning.warmup import compile_scene

    one = np.zeros((1, 1), dtype=np.int64)
    derived(compile_scene(), one, one - 1, one, np.zeros((1, 1), dtype=bool))


@njit(cache=True)
def _replay(  # pragma: no cover - compiled
    D: NDArray[np.float64], base_to: NDArray[np.float64], n_r: int, n_o: int, r1: NDArray[np.int64],
    r2: NDArray[np.int64], obj: NDArray[np.int64], padding: NDArray[np.bool_], out: NDArray[np.float32],
) -> None:
    """Each sequence replayed task by task into ``out`` (indices into ``D`` as :func:`_points` lays them out)."""
    B, T = padding.shape
    home, start, goal, meet0 = n_r, 2 * n_r, 2 * n_r + n_o, 2 * n_r + 2 * n_o
    loc = np.empty(n_r, dtype=np.int64)
    clock = np.empty(n_r)
    count = np.empty(n_r)
    for b in range(B):
        for r in range(n_r):
            loc[r] = r
            clock[r] = 0.0
            count[r] = 0.0
        tasks = 0
        for t in range(T):
            if padding[b, t]:
                break
            tasks += 1
            a, o = r1[b, t], obj[b, t]
            hand = r2[b, t] >= 0
            c = r2[b, t] if hand else a
            s, g, m = start + o, goal + o, meet0 + a * n_r + c
            reach = D[loc[a], s]
            if hand:
                carry = D[s, m]
                to_meet = D[loc[c], m]
                done = max(clock[a] + reach + carry, clock[c] + to_meet)
                d_pass, k2, clock2, placer = to_meet + D[m, g], count[c], done + D[m, g], c
            else:
                carry = D[s, g]
                done = clock[a] + reach + carry
                d_pass, k2, clock2, placer = 0.0, 0.0, 0.0, a
            out[b, t, 0], out[b, t, 1], out[b, t, 2] = reach, carry, d_pass
            out[b, t, 3], out[b, t, 4], out[b, t, 5], out[b, t, 6] = count[a], k2, done, clock2
            out[b, t, 7], out[b, t, 8] = base_to[a, o], base_to[placer, n_o + o]
            clock[a], loc[a] = done, m if hand else g
            count[a] += 1.0
            if hand:
                clock[c], loc[c] = clock2, g
                count[c] += 1.0
        span = 0.0
        load = 0.0
        for r in range(n_r):
            span = max(span, clock[r] + D[loc[r], home + r])
            load = max(load, count[r])
        for t in range(tasks):
            out[b, t, 9] = span
            out[b, t, 10] = load
