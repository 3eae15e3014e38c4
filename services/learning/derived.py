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
    padded rows); zero on padded rows. Vectorised over the batch, one pass per task position."""
    B, T = padding.shape
    out = np.zeros((B, T, len(DERIVED_COLUMNS)), dtype=np.float32)
    if B == 0:
        return out
    pts, n_r, n_o = _points(scene)
    D = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    home, start, goal, meet0 = n_r, 2 * n_r, 2 * n_r + n_o, 2 * n_r + 2 * n_o
    bases = np.asarray([r.base.pos for r in scene.robots], dtype=np.float64)
    base_to = np.linalg.norm(bases[:, None, :] - pts[None, start : meet0, :], axis=-1)  # R × 2O
    rows = np.arange(B)
    loc = np.tile(np.arange(n_r), (B, 1))
    clock = np.zeros((B, n_r))
    count = np.zeros((B, n_r))
    for t in range(T):
        active = ~padding[:, t]
        if not active.any():
            break
        a = np.where(active, r1[:, t], 0)
        hand = active & (r2[:, t] >= 0)
        b = np.where(hand, r2[:, t], a)
        o = np.where(active, obj[:, t], 0)
        s, g, m = start + o, goal + o, meet0 + a * n_r + b
        reach = D[loc[rows, a], s]
        carry = np.where(hand, D[s, m], D[s, g])
        to_meet = D[loc[rows, b], m]
        d_pass = np.where(hand, to_meet + D[m, g], 0.0)
        arrive_a = clock[rows, a] + reach + carry
        handed = np.maximum(arrive_a, clock[rows, b] + to_meet)
        clock_a = np.where(hand, handed, arrive_a)
        clock_b = handed + D[m, g]
        placer = np.where(hand, b, a)
        cols = [reach, carry, d_pass, count[rows, a], np.where(hand, count[rows, b], 0.0), clock_a,
                np.where(hand, clock_b, 0.0), base_to[a, o], base_to[placer, n_o + o]]
        out[:, t, : len(cols)] = np.where(active[:, None], np.stack(cols, axis=1), 0.0)
        upd = active
        clock[rows[upd], a[upd]] = clock_a[upd]
        loc[rows[upd], a[upd]] = np.where(hand, m, g)[upd]
        count[rows[upd], a[upd]] += 1
        clock[rows[hand], b[hand]] = clock_b[hand]
        loc[rows[hand], b[hand]] = g[hand]
        count[rows[hand], b[hand]] += 1
    span = (clock + D[loc, home + np.arange(n_r)[None, :]]).max(axis=1)
    valid = ~padding
    out[..., -2] = np.where(valid, span[:, None], 0.0)
    out[..., -1] = np.where(valid, count.max(axis=1)[:, None], 0.0)
    return out
