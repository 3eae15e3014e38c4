"""ST-RRT* (Grothe, Hartmann, Orthey, Toussaint, ICRA 2022): time-optimal single-robot planning in space-time.

A port of OMPL's ``STRRTstar`` (with ``SpaceTimeStateSpace`` and ``ConditionalStateSampler``) to numba.
A state is (q, t): joint angles and time in grid steps. A motion (q₁, t₁) → (q₂, t₂) is allowed only for
t₂ > t₁ and ``max_j |Δq_j| / vmax_j ≤ Δt`` (vmax in rad per step). The goal is open in time: any of
several goal configurations, reached at any t in [t_lb, t_max].

Algorithm (OMPL's structure, see ``reference/st-rrt-star.md``): a start tree grows forward in time, a
goal tree rooted at sampled goal states (q_goal, t) grows backward; each iteration extends one tree towards
a conditionally sampled state and tries to connect the other (connect-style), then the roles swap. The time
bound grows by batches until a solution exists, then shrinks to the best arrival; after each improvement
both trees are pruned and orphaned goal-tree branches are reattached. The goal tree is rewired
(k-nearest) when that lowers a state's arrival.

Differences from OMPL, all deliberate:

- Distances are directed: a node that cannot reach (start tree) or be reached from (goal tree) the target
  forward in time within the velocity limit is infinitely far, so nearest-neighbour and rewiring
  candidates are always feasible (OMPL uses ``|Δt|`` and lets the motion check reject them).
- The spatial term of the metric is the minimum travel time ``max_j |Δq_j| / vmax_j`` (steps), i.e. OMPL's
  space with each joint scaled by 1/vmax and vMax = 1, so space and time share one unit.
- The conditional sampler bounds t analytically, ``t ∈ [t_start + d(q_start, q), t_bound − min_g d(q, g)]``
  (OMPL takes the right bound from the goal states sampled so far), and q is drawn from the box of states
  that can lie on a path within the bound (``informed``; OMPL samples the whole joint box).
- Time-bound factors scale the duration ``t_lb − t_start``, not the absolute time (equal for t_start = 0).
- The growing bound is capped by ``t_max``; reaching it switches to OMPL's bounded-time mode.
- A goal state (q_g, t) must also be able to wait at q_g until the next grid step ``ceil(t)``, so the
  trajectory on the integer grid (``to_grid``) is valid too.
- Roots and connection counts are recomputed exactly after pruning and rewiring (OMPL updates the root of
  a rewired state but not of its descendants).
- Not ported: radius rewiring (k-nearest or off only), approximate solutions when unsolved, the
  start/goal pair check, the distance-between-trees report. Termination (budget, iterations, grid
  optimum, stall) is this project's; OMPL leaves it to a termination condition.

Validity functions are numba functions ``state_valid(world, r, q, t, timeline) -> bool`` and
``motion_valid(world, r, q_a, t_a, q_b, t_b, timeline) -> bool`` (``t_a < t_b``; the planner checks the
velocity limit and the end state itself). They are passed as first-class functions of one exact signature,
so the planner is compiled once per (world, timeline) type and cached on disk, whatever the functions.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit, typeof, types
from numba.core.types.function_type import CompileResultWAP
from numba.extending import typeof_impl
from numpy.typing import ArrayLike, NDArray

from services.planning.strrt_params import StrrtParams

__all__ = ["StrrtParams", "StrrtResult", "StrrtStats", "plan_strrt", "to_grid"]

FloatArray = NDArray[np.float64]

# Grow states (OMPL's GrowState).
TRAPPED, ADVANCED, REACHED = 0, 1, 2
# Return codes of one chunk of iterations.
_CONTINUE, _DONE, _GROW = 0, 1, 2

# Integer state (IS).
_NS, _NG, _ITER, _START_NEXT, _NBS, _BATCH, _FIRST, _BOUNDED, _FORCE_GOAL = 0, 1, 2, 3, 4, 5, 6, 7, 8
_SOLVED, _NSOL, _BEST_LEN, _RR, _N_OLD, _N_NEW, _NEW_CUM, _SAMPLES, _BEST_GOAL = 9, 10, 11, 12, 13, 14, 15, 16, 17
_LAST_IMPROVE, _CAP_HIT, _N_SV, _N_MV, _N_IS = 18, 19, 20, 21, 22
# Float state (FS).
_UB, _OLDF, _NEWF, _OLD_PROB, _BEST_T, _T_LB, _T_START, _T_MAX, _N_FS = 0, 1, 2, 3, 4, 5, 6, 7, 8
# Float parameters (PF).
_RANGE, _TW, _INIT_F, _F_INC, _K_RRT, _APPROX, _GOAL_BIAS, _N_PF = 0, 1, 2, 3, 4, 5, 6, 7
# Integer parameters (PI).
_BATCH0, _RATIO, _MAX_TRIES, _UNIFORM, _REWIRE, _INFORMED, _STOP_GRID, _STALL, _GRID, _N_PI = range(10)

_EPS = 1e-9
"""Tolerance (steps) of the velocity check and of the time bound."""
_KMAX = 256
_NO_HORIZON = 1e9
"""Stand-in horizon (steps after t_start) when none is given: keeps the growing bound finite."""
_INF = np.inf


# ----------------------------------------------------------------------------------------------- random numbers


@njit(cache=True)
def _rotl(x: Any, k: int) -> Any:
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True)
def _uniform(s: Any) -> float:
    """xoshiro256** in the planner's own state (deterministic, independent of numba's global RNG)."""
    s0, s1, s2, s3 = s[0], s[1], s[2], s[3]
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[0], s[1], s[2], s[3] = s0, s1, s2, s3
    return float(result >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def _seed_state(seed: int) -> NDArray[np.uint64]:
    """splitmix64 expansion of a seed into xoshiro256** state."""
    mask = (1 << 64) - 1
    x = seed & mask
    out = []
    for _ in range(4):
        x = (x + 0x9E3779B97F4A7C15) & mask
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        out.append(z ^ (z >> 31))
    return np.array(out, dtype=np.uint64)


# ----------------------------------------------------------------------------------------------- space-time metric


@njit(cache=True)
def _travel(a: Any, b: Any, iv: Any) -> float:
    """Minimum travel time (steps) between configurations: max_j |Δq_j| / vmax_j."""
    m = 0.0
    for j in range(a.shape[0]):
        d = abs(a[j] - b[j]) * iv[j]
        if d > m:
            m = d
    return m


@njit(cache=True)
def _min_travel_to_goals(q: Any, GQ: Any, iv: Any) -> float:
    m = _INF
    for g in range(GQ.shape[0]):
        d = _travel(q, GQ[g], iv)
        if d < m:
            m = d
    return m


@njit(cache=True)
def _dist(
    Q: Any, T: Any, tree: int, i: int, xq: Any, xt: float, iv: Any, w: float, direction: int, cut: float
) -> float:
    """Directed space-time distance between node i and x; ``direction`` +1: node before x, −1: after.

    ``(1 − w)·travel + w·Δt`` where the motion is feasible forward in time, else inf (also when ≥ ``cut``).
    """
    dt = (xt - T[tree, i]) * direction
    if dt <= 0.0 or w * dt >= cut:
        return _INF
    lim = dt + _EPS
    m = 0.0
    for j in range(xq.shape[0]):
        d = abs(Q[tree, i, j] - xq[j]) * iv[j]
        if d > lim:
            return _INF
        if d > m:
            m = d
    return (1.0 - w) * m + w * dt


@njit(cache=True)
def _nearest(tr: Any, pb: Any, st: Any, tree: int, xq: Any, xt: float) -> int:
    Q, T, _P, _C, _N, _K, _G, ALIVE, _B = tr
    iv = pb[5]
    PF, IS = st[0], st[3]
    direction = 1 if tree == 0 else -1
    best = _INF
    bi = -1
    for i in range(IS[_NS + tree]):
        if ALIVE[tree, i] == 0:
            continue
        d = _dist(Q, T, tree, i, xq, xt, iv, PF[_TW], direction, best)
        if d < best:
            best = d
            bi = i
    return bi


@njit(cache=True)
def _knearest(tr: Any, pb: Any, st: Any, tree: int, xq: Any, xt: float, direction: int, k: int) -> int:
    """The k nearest feasible nodes into KI (sorted by distance, KD); returns how many."""
    Q, T, _P, _C, _N, _K, _G, ALIVE, _B = tr
    iv = pb[5]
    PF, IS, KI, KD = st[0], st[3], st[6], st[7]
    cnt = 0
    for i in range(IS[_NS + tree]):
        if ALIVE[tree, i] == 0:
            continue
        cut = KD[cnt - 1] if cnt == k else _INF
        d = _dist(Q, T, tree, i, xq, xt, iv, PF[_TW], direction, cut)
        if d == _INF:
            continue
        pos = cnt if cnt < k else k - 1
        while pos > 0 and KD[pos - 1] > d:
            KI[pos] = KI[pos - 1]
            KD[pos] = KD[pos - 1]
            pos -= 1
        KI[pos] = i
        KD[pos] = d
        if cnt < k:
            cnt += 1
    return cnt


@njit(cache=True)
def _k_neighbours(st: Any, n: int) -> int:
    """OMPL's k-nearest count ``ceil(k_rrt · log(n + 1))`` for a tree of n nodes."""
    k = int(math.ceil(st[0][_K_RRT] * math.log(n + 1.0)))
    return max(1, min(k, st[6].shape[0]))


@njit(cache=True)
def _draw_time(rng: Any, lo: float, hi: float, grid: bool) -> float:
    """Uniform time in [lo, hi] (an integer one when ``grid``); NaN when there is none."""
    if grid:
        a = math.ceil(lo - _EPS)
        b = math.floor(hi + _EPS)
        if a > b:
            return np.nan
        return float(a + min(b - a, int(_uniform(rng) * (b - a + 1))))
    if lo > hi:
        return np.nan
    return lo if lo == hi else lo + _uniform(rng) * (hi - lo)


@njit(cache=True)
def _root(P: Any, i: int) -> int:
    while P[1, i] >= 0:
        i = P[1, i]
    return i


# ----------------------------------------------------------------------------------------------- tree growth


@njit(cache=True)
def _grow_single(
    sv: Any, mv: Any, world: Any, r: int, tl: Any, tr: Any, pb: Any, st: Any,
    tree: int, xq: Any, xt: float, nidx: int, reuse: int,
) -> tuple[int, int]:  # fmt: skip
    """Extend ``tree`` from node ``nidx`` towards x by at most ``range`` (OMPL ``growTreeSingle``).

    ``reuse`` ≥ 0 (goal tree): on reaching x, re-parent that existing node instead of adding a copy.
    """
    Q, T, P, CONN, NCON, KIND, GIDX, ALIVE, _B = tr
    iv = pb[5]
    PF, PI, IS, W = st[0], st[1], st[3], st[5]
    direction = 1 if tree == 0 else -1
    f = 1.0
    d = _dist(Q, T, tree, nidx, xq, xt, iv, PF[_TW], direction, _INF)
    if d == _INF:
        return TRAPPED, -1
    nq = W[1]
    nt = xt
    if d > PF[_RANGE]:
        f = PF[_RANGE] / d
        nt = T[tree, nidx] + f * (xt - T[tree, nidx])
        if PI[_GRID] == 1:  # stop on the grid: at least one step
            span = xt - T[tree, nidx]
            steps = max(1.0, round(f * abs(span)))
            f = steps / abs(span)
            nt = T[tree, nidx] + math.copysign(steps, span)
    reach = f >= 1.0
    if reach:
        nq[:] = xq
        nt = xt
    else:
        for j in range(xq.shape[0]):
            nq[j] = Q[tree, nidx, j] + f * (xq[j] - Q[tree, nidx, j])
        if nt == T[tree, nidx]:
            return TRAPPED, -1
    IS[_N_SV] += 1
    if not sv(world, r, nq, nt, tl):
        return TRAPPED, -1
    IS[_N_MV] += 1
    if tree == 0:
        ok = mv(world, r, Q[0, nidx], T[0, nidx], nq, nt, tl)
    else:
        ok = mv(world, r, nq, nt, Q[1, nidx], T[1, nidx], tl)
    if not ok:
        return TRAPPED, -1
    if reach and reuse >= 0:
        P[tree, reuse] = nidx
        return REACHED, reuse
    n = IS[_NS + tree]
    if n >= Q.shape[1]:
        IS[_CAP_HIT] = 1
        return TRAPPED, -1
    Q[tree, n] = nq
    T[tree, n] = nt
    P[tree, n] = nidx
    ALIVE[tree, n] = 1
    if tree == 1:
        CONN[n] = -1
        NCON[n] = 0
        KIND[n] = 0
        GIDX[n] = -1
    IS[_NS + tree] = n + 1
    return (REACHED if reach else ADVANCED), n


@njit(cache=True)
def _grow_tree(
    sv: Any, mv: Any, world: Any, r: int, tl: Any, tr: Any, pb: Any, st: Any,
    tree: int, xq: Any, xt: float, connect: bool, reuse: int,
) -> tuple[int, int]:  # fmt: skip
    """OMPL ``growTree``: connect (repeat from the nearest until reached or trapped) or one extension
    from the k-nearest neighbourhood, nearest first in the start tree, earliest root first in the goal tree.
    """
    P, IS, PI, KI, KD = tr[2], st[3], st[1], st[6], st[7]
    T = tr[1]
    if connect:
        gs = ADVANCED
        last = -1
        while gs == ADVANCED:
            ni = _nearest(tr, pb, st, tree, xq, xt)
            if ni < 0:
                return TRAPPED, last
            gs, idx = _grow_single(sv, mv, world, r, tl, tr, pb, st, tree, xq, xt, ni, reuse)
            if gs != TRAPPED:
                last = idx
        return gs, last
    if PI[_REWIRE] == 0:
        ni = _nearest(tr, pb, st, tree, xq, xt)
        if ni < 0:
            return TRAPPED, -1
        return _grow_single(sv, mv, world, r, tl, tr, pb, st, tree, xq, xt, ni, -1)
    direction = 1 if tree == 0 else -1
    cnt = _knearest(tr, pb, st, tree, xq, xt, direction, _k_neighbours(st, IS[_NS + tree]))
    if tree == 1:  # sort by arrival time of the root (stable: ties stay nearest first)
        for c in range(cnt):
            KD[c] = T[1, _root(P, KI[c])]
        for c in range(1, cnt):
            ki, kd = KI[c], KD[c]
            pos = c
            while pos > 0 and KD[pos - 1] > kd:
                KI[pos] = KI[pos - 1]
                KD[pos] = KD[pos - 1]
                pos -= 1
            KI[pos] = ki
            KD[pos] = kd
    for c in range(cnt):
        gs, idx = _grow_single(sv, mv, world, r, tl, tr, pb, st, tree, xq, xt, KI[c], -1)
        if gs != TRAPPED:
            return gs, idx
    return TRAPPED, -1


@njit(cache=True)
def _rewire_goal_tree(sv: Any, mv: Any, world: Any, r: int, tl: Any, tr: Any, pb: Any, st: Any, a: int) -> bool:
    """Re-parent earlier neighbours of the new goal-tree node ``a`` to it where that lowers their arrival.

    Returns whether a state connected to the start tree now arrives before the bound (a new solution).
    """
    Q, T, P, _C, NCON = tr[0], tr[1], tr[2], tr[3], tr[4]
    FS, IS, KI = st[2], st[3], st[6]
    cnt = _knearest(tr, pb, st, 1, Q[1, a], T[1, a], 1, _k_neighbours(st, IS[_NG]))
    goal_t = T[1, _root(P, a)]
    solved = False
    for c in range(cnt):
        o = KI[c]
        if not goal_t < T[1, _root(P, o)]:
            continue
        IS[_N_MV] += 1
        if not mv(world, r, Q[1, o], T[1, o], Q[1, a], T[1, a], tl):
            continue
        nc = NCON[o]
        p = P[1, o]
        while nc > 0 and p >= 0:
            NCON[p] -= nc
            p = P[1, p]
        P[1, o] = a
        if nc > 0:
            p = a
            while p >= 0:
                NCON[p] += nc
                p = P[1, p]
            if goal_t < FS[_UB]:
                solved = True
    return solved


# ----------------------------------------------------------------------------------------------- sampling


@njit(cache=True)
def _goal_bounds(pb: Any, st: Any, gi: int, mode: int) -> tuple[float, float]:
    """Right time bound for goal gi in the sampled region (mode 0 bounded, 1 old batch, 2 new batch),
    and (mode 2) the old region's bound."""
    GD = pb[2]
    FS = st[2]
    ts = FS[_T_START]
    if mode == 0:
        return FS[_UB], -_INF
    old = min(ts + GD[gi] * FS[_OLDF], FS[_T_MAX])
    if mode == 1:
        return old, -_INF
    return min(ts + GD[gi] * FS[_NEWF], FS[_T_MAX]), old


@njit(cache=True)
def _sample_state(pb: Any, st: Any, mode: int, xq: Any) -> tuple[bool, float]:
    """OMPL's conditional sampler: q first, then t in the interval the start and the bound leave open."""
    QS, GQ, GD, LO, HI, IV, VM = pb
    PF, PI, FS, _IS, RNG, W = st[0], st[1], st[2], st[3], st[4], st[5]
    ts = FS[_T_START]
    G, D = GQ.shape[0], GQ.shape[1]
    slo, shi = W[2], W[3]
    if PI[_INFORMED] == 1:
        slo[:] = _INF
        shi[:] = -_INF
        for gi in range(G):
            right, _old = _goal_bounds(pb, st, gi, mode)
            budget = right - ts
            if budget < GD[gi] - _EPS:
                continue
            for j in range(D):
                gap = abs(GQ[gi, j] - QS[j])
                h = max(0.0, 0.5 * (budget * VM[j] - gap))
                slo[j] = min(slo[j], min(QS[j], GQ[gi, j]) - h)
                shi[j] = max(shi[j], max(QS[j], GQ[gi, j]) + h)
        for j in range(D):
            slo[j] = max(slo[j], LO[j])
            shi[j] = min(shi[j], HI[j])
            if slo[j] > shi[j]:
                return False, 0.0
    else:
        slo[:] = LO
        shi[:] = HI
    for _ in range(PI[_MAX_TRIES]):
        if PF[_GOAL_BIAS] > 0.0 and _uniform(RNG) < PF[_GOAL_BIAS]:
            xq[:] = GQ[min(G - 1, int(_uniform(RNG) * G))]
        else:
            for j in range(D):
                xq[j] = slo[j] + _uniform(RNG) * (shi[j] - slo[j])
        left = ts + _travel(QS, xq, IV)
        right = -_INF
        left_old = -_INF
        for gi in range(G):
            tt = _travel(xq, GQ[gi], IV)
            b, b_old = _goal_bounds(pb, st, gi, mode)
            right = max(right, b - tt)
            left_old = max(left_old, b_old - tt)
        if mode == 2 and left_old < right:
            left = max(left, left_old)
        if left <= right:
            t = _draw_time(RNG, left, right, PI[_GRID] == 1)
            if not np.isnan(t):
                return True, t
    return False, 0.0


@njit(cache=True)
def _sample_goal(
    sv: Any, mv: Any, world: Any, r: int, tl: Any, tr: Any, pb: Any, st: Any, tries: int, old: bool
) -> int:
    """OMPL ``nextGoal``/``sampleGoalTime``: a valid goal state (goal configurations round-robin) as a new
    goal-tree root, or −1 after ``tries`` failures."""
    Q, T, P, CONN, NCON, KIND, GIDX, ALIVE, _B = tr
    GQ, GD = pb[1], pb[2]
    PI, FS, IS, RNG = st[1], st[2], st[3], st[4]
    ts = FS[_T_START]
    G = GQ.shape[0]
    for _ in range(tries):
        gi = IS[_RR]
        IS[_RR] = (gi + 1) % G
        ltb = ts + GD[gi]
        if IS[_BOUNDED] == 1:
            lo, hi = ltb, FS[_UB]
        elif old:
            lo, hi = ltb, ts + GD[gi] * FS[_OLDF]
        else:
            lo, hi = ts + GD[gi] * FS[_OLDF], ts + GD[gi] * FS[_NEWF]
        t = _draw_time(RNG, lo, min(hi, FS[_T_MAX]), PI[_GRID] == 1)
        if np.isnan(t):
            continue
        g = GQ[gi]
        IS[_N_SV] += 1
        if not sv(world, r, g, t, tl):
            continue
        t_grid = float(math.ceil(t - _EPS))
        if t_grid > t:
            IS[_N_MV] += 1
            if not mv(world, r, g, t, g, t_grid, tl):
                continue
        n = IS[_NG]
        if n >= Q.shape[1]:
            IS[_CAP_HIT] = 1
            return -1
        Q[1, n] = g
        T[1, n] = t
        P[1, n] = -1
        CONN[n] = -1
        NCON[n] = 0
        GIDX[n] = gi
        ALIVE[1, n] = 1
        IS[_NG] = n + 1
        if old:
            KIND[n] = 1
            IS[_N_OLD] += 1
        else:
            KIND[n] = 2
            IS[_N_NEW] += 1
            IS[_NEW_CUM] += 1
        IS[_NBS] += 1
        IS[_SAMPLES] += 1
        return n
    return -1


# ----------------------------------------------------------------------------------------------- time bound, solutions


@njit(cache=True)
def _transfer_goals(tr: Any, st: Any) -> None:
    """New-batch goal states join the old batch."""
    KIND, IS = tr[5], st[3]
    if IS[_N_NEW] == 0:
        return
    for i in range(IS[_NG]):
        if KIND[i] == 2:
            KIND[i] = 1
    IS[_N_OLD] += IS[_N_NEW]
    IS[_N_NEW] = 0


@njit(cache=True)
def _increase_time_bound(tr: Any, pb: Any, st: Any, same_bounds: bool) -> None:
    """OMPL ``increaseTimeBound``, capped by the horizon (bounded mode once the old region reaches it)."""
    GD = pb[2]
    PF, PI, FS, IS = st[0], st[1], st[2], st[3]
    f = PF[_F_INC]
    FS[_OLDF] = FS[_NEWF] * f if same_bounds else FS[_NEWF]
    FS[_NEWF] *= f
    IS[_START_NEXT] = 1
    if PI[_UNIFORM] == 1:
        IS[_BATCH] = int(math.ceil(2.0 * (f - 1.0) * (IS[_NS] + IS[_NG])))
    IS[_NBS] = 0
    if FS[_T_START] + GD.min() * FS[_OLDF] >= FS[_T_MAX]:
        IS[_BOUNDED] = 1
        FS[_UB] = FS[_T_MAX]
        _transfer_goals(tr, st)


@njit(cache=True)
def _best_connection(tr: Any, st: Any) -> tuple[int, float]:
    """The goal-tree node connected to the start tree whose root arrives first."""
    T, P, CONN = tr[1], tr[2], tr[3]
    IS = st[3]
    best_g = -1
    best_t = _INF
    for g in range(IS[_NG]):
        if CONN[g] >= 0:
            t = T[1, _root(P, g)]
            if t < best_t:
                best_t = t
                best_g = g
    return best_g, best_t


@njit(cache=True)
def _prune_start_tree(tr: Any, pb: Any, st: Any) -> None:
    """Drop start-tree states that cannot reach a goal configuration within the bound (and their subtrees)."""
    Q, T, P, CONN, ALIVE = tr[0], tr[1], tr[2], tr[3], tr[7]
    GQ, IV = pb[1], pb[5]
    FS, IS = st[2], st[3]
    n = IS[_NS]
    ub = FS[_UB] + _EPS
    newidx = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        keep = i == 0
        if not keep:
            p = newidx[P[0, i]]
            keep = p >= 0 and T[0, i] + _min_travel_to_goals(Q[0, i], GQ, IV) <= ub
        if keep:
            newidx[i] = m
            if m != i:
                Q[0, m] = Q[0, i]
                T[0, m] = T[0, i]
            P[0, m] = -1 if i == 0 else newidx[P[0, i]]
            m += 1
        else:
            newidx[i] = -1
    ALIVE[0, m:n] = 0
    IS[_NS] = m
    for g in range(IS[_NG]):
        if CONN[g] >= 0:
            CONN[g] = newidx[CONN[g]]


@njit(cache=True)
def _prune_goal_tree(sv: Any, mv: Any, world: Any, r: int, tl: Any, tr: Any, pb: Any, st: Any) -> int:
    """OMPL ``pruneGoalTree``: drop goal states later than the bound, reattach their descendants to the
    remaining goal tree where possible, compact the arrays. Returns a goal-tree node connected to the start
    tree that now arrives before the bound (a new solution), or −1."""
    Q, T, P, CONN, NCON, KIND, GIDX, ALIVE, _B = tr
    GQ, IV = pb[1], pb[5]
    FS, IS = st[2], st[3]
    n = IS[_NG]
    cap = Q.shape[1]
    ub = FS[_UB] + _EPS
    status = np.zeros(cap, np.int8)  # 0 undecided, 1 kept, 2 dropped
    rootof = np.full(n, -1, np.int64)
    depth = np.zeros(n, np.int64)
    stack = np.empty(n, np.int64)
    for i in range(n):
        if P[1, i] < 0:
            rootof[i] = i
            status[i] = 1 if T[1, i] <= ub else 2
    for i in range(n):
        k = 0
        j = i
        while rootof[j] < 0:
            stack[k] = j
            k += 1
            j = P[1, j]
        rt, dj = rootof[j], depth[j]
        for s in range(k - 1, -1, -1):
            dj += 1
            rootof[stack[s]] = rt
            depth[stack[s]] = dj
    orphans = np.empty(n, np.int64)
    n_orph = 0
    any_kept = False
    for i in range(n):
        if status[i] == 0:
            if status[rootof[i]] == 1:
                status[i] = 1
            else:
                orphans[n_orph] = i
                n_orph += 1
        if status[i] == 1:
            any_kept = True
        ALIVE[1, i] = 1 if status[i] == 1 else 0
    if n_orph > 0:
        order = np.argsort(depth[orphans[:n_orph]], kind="mergesort")
        for oi in order:
            o = orphans[oi]
            if status[P[1, o]] == 1:  # its parent was reattached: it follows
                status[o] = 1
                ALIVE[1, o] = 1
                continue
            ok = False
            if any_kept and T[1, o] + _min_travel_to_goals(Q[1, o], GQ, IV) <= ub:
                gs, _idx = _grow_tree(sv, mv, world, r, tl, tr, pb, st, 1, Q[1, o], T[1, o], True, o)
                ok = gs == REACHED
            status[o] = 1 if ok else 2
            ALIVE[1, o] = 1 if ok else 0
    total = IS[_NG]
    status[n:total] = 1  # added while reattaching
    newidx = np.full(total, -1, np.int64)
    m = 0
    for i in range(total):
        if status[i] == 1:
            newidx[i] = m
            m += 1
    n_old = 0
    n_new = 0
    for i in range(total):
        j = newidx[i]
        if j < 0:
            continue
        if j != i:
            Q[1, j] = Q[1, i]
            T[1, j] = T[1, i]
            CONN[j] = CONN[i]
            KIND[j] = KIND[i]
            GIDX[j] = GIDX[i]
        P[1, j] = -1 if P[1, i] < 0 else newidx[P[1, i]]
        if KIND[j] == 1:
            n_old += 1
        elif KIND[j] == 2:
            n_new += 1
    ALIVE[1, :m] = 1
    ALIVE[1, m:total] = 0
    IS[_NG] = m
    IS[_N_OLD] = n_old
    IS[_N_NEW] = n_new
    NCON[:m] = 0
    for g in range(m):
        if CONN[g] >= 0:
            p = g
            while p >= 0:
                NCON[p] += 1
                p = P[1, p]
    best_g, best_t = _best_connection(tr, st)
    if best_g >= 0 and best_t < FS[_UB]:
        return best_g
    return -1


@njit(cache=True)
def _store_path(tr: Any, st: Any, s: int, g: int) -> None:
    """Copy start root → s, then g → goal root, into the best-path buffer."""
    Q, T, P, BEST = tr[0], tr[1], tr[2], tr[8]
    IS = st[3]
    D = Q.shape[2]
    n1 = 0
    a = s
    while a >= 0:
        n1 += 1
        a = P[0, a]
    a = s
    for k in range(n1 - 1, -1, -1):
        BEST[k, :D] = Q[0, a]
        BEST[k, D] = T[0, a]
        a = P[0, a]
    k = n1
    a = g
    while a >= 0:
        BEST[k, :D] = Q[1, a]
        BEST[k, D] = T[1, a]
        k += 1
        a = P[1, a]
    IS[_BEST_LEN] = k


@njit(cache=True)
def _construct_solution(
    sv: Any, mv: Any, world: Any, r: int, tl: Any, tr: Any, pb: Any, st: Any, s: int, g: int
) -> bool:
    """OMPL ``constructSolution``: record the connection s → g; if it improves the arrival, keep the path,
    tighten the bound, prune, and repeat while pruning's reattachment yields better solutions."""
    T, P, CONN, NCON, GIDX = tr[1], tr[2], tr[3], tr[4], tr[6]
    PF, FS, IS = st[0], st[2], st[3]
    improved = False
    while True:
        if CONN[g] < 0:
            CONN[g] = s
            p = g
            while p >= 0:
                NCON[p] += 1
                p = P[1, p]
        root = _root(P, g)
        new_t = T[1, root]
        if new_t > FS[_UB] or (IS[_NSOL] > 0 and new_t >= FS[_UB]):
            return improved
        improved = True
        IS[_NSOL] += 1
        IS[_BOUNDED] = 1
        _transfer_goals(tr, st)
        _store_path(tr, st, s, g)
        FS[_BEST_T] = new_t
        IS[_BEST_GOAL] = GIDX[root]
        IS[_LAST_IMPROVE] = IS[_ITER]
        FS[_UB] = (new_t - FS[_T_LB]) * PF[_APPROX] + FS[_T_LB]
        _prune_start_tree(tr, pb, st)
        g = _prune_goal_tree(sv, mv, world, r, tl, tr, pb, st)
        if g < 0:
            return improved
        s = CONN[g]


@njit(cache=True)
def _finished(st: Any) -> bool:
    PI, FS, IS = st[1], st[2], st[3]
    if IS[_SOLVED] == 0:
        return False
    if FS[_UB] <= FS[_T_LB]:
        return True
    if PI[_STOP_GRID] == 1 and math.ceil(FS[_BEST_T] - _EPS) <= math.ceil(FS[_T_LB] - _EPS):
        return True
    return PI[_STALL] > 0 and IS[_ITER] - IS[_LAST_IMPROVE] >= PI[_STALL]


# ----------------------------------------------------------------------------------------------- main loop


@njit(cache=True)
def _start_valid(sv: Any, world: Any, r: int, tl: Any, tr: Any) -> bool:
    return sv(world, r, tr[0][0, 0], tr[1][0, 0], tl)


@njit(cache=True)
def _iterate(sv: Any, mv: Any, world: Any, r: int, tl: Any, tr: Any, pb: Any, st: Any, n_iter: int) -> int:
    """Run up to ``n_iter`` iterations of OMPL's ``STRRTstar::solve`` loop on the persistent state; return
    early at the first solution, so that the caller sees when it was found."""
    Q, T, P = tr[0], tr[1], tr[2]
    PF, PI, FS, IS, RNG, W = st[0], st[1], st[2], st[3], st[4], st[5]
    cap = Q.shape[1]
    xq = W[0]
    end = IS[_ITER] + n_iter
    while IS[_ITER] < end:
        if IS[_CAP_HIT] == 1 or IS[_NS] >= cap - 1 or IS[_NG] >= cap - 1:
            return _GROW
        if _finished(st):
            return _DONE
        IS[_ITER] += 1
        tree = 0 if IS[_START_NEXT] == 1 else 1
        IS[_START_NEXT] = 1 - IS[_START_NEXT]
        other = 1 - tree

        if IS[_BOUNDED] == 0 and IS[_NBS] >= IS[_BATCH]:  # batch is full
            if IS[_FIRST] == 1:
                IS[_FIRST] = 0
                FS[_OLD_PROB] = 0.5 / PF[_F_INC]
            _increase_time_bound(tr, pb, st, False)
            _transfer_goals(tr, st)
            continue

        old = IS[_FIRST] == 1 or IS[_BOUNDED] == 1 or PI[_UNIFORM] == 0 or _uniform(RNG) <= FS[_OLD_PROB]

        # goal sampling
        if old:
            if IS[_N_OLD] == 0 and IS[_BOUNDED] == 1:
                _sample_goal(sv, mv, world, r, tl, tr, pb, st, IS[_BATCH], True)
            elif IS[_N_OLD] == 0:
                if _sample_goal(sv, mv, world, r, tl, tr, pb, st, IS[_BATCH], True) < 0:
                    _increase_time_bound(tr, pb, st, True)
                    continue
            elif IS[_FORCE_GOAL] == 1 or IS[_N_OLD] < max(0, IS[_NG] - IS[_NEW_CUM]) // PI[_RATIO]:
                _sample_goal(sv, mv, world, r, tl, tr, pb, st, 1, True)
                IS[_FORCE_GOAL] = 0
        else:
            if IS[_N_NEW] == 0:
                if _sample_goal(sv, mv, world, r, tl, tr, pb, st, IS[_BATCH], False) < 0:
                    _increase_time_bound(tr, pb, st, False)
                    continue
            elif IS[_FORCE_GOAL] == 1 or IS[_N_NEW] < IS[_NEW_CUM] // PI[_RATIO]:
                _sample_goal(sv, mv, world, r, tl, tr, pb, st, 1, False)
                IS[_FORCE_GOAL] = 0

        # random state
        mode = 0 if IS[_BOUNDED] == 1 else (1 if old else 2)
        ok, xt = _sample_state(pb, st, mode, xq)
        if not ok:
            IS[_FORCE_GOAL] = 1
            continue
        IS[_SAMPLES] += 1

        # extend
        gs, added = _grow_tree(sv, mv, world, r, tl, tr, pb, st, tree, xq, xt, False, -1)
        if gs == TRAPPED:
            continue
        IS[_NBS] += 1
        new_solution = False
        s = -1
        g = -1
        if tree == 1 and PI[_REWIRE] == 1 and _rewire_goal_tree(sv, mv, world, r, tl, tr, pb, st, added):
            g, _t = _best_connection(tr, st)
            if g >= 0:
                s = tr[3][g]
                new_solution = True
        if gs != REACHED:
            xq[:] = Q[tree, added]
            xt = T[tree, added]

        # connect
        if not new_solution:
            before = IS[_NS] + IS[_NG]
            gsc, cidx = _grow_tree(sv, mv, world, r, tl, tr, pb, st, other, xq, xt, True, -1)
            if gsc == REACHED:
                s, g = (added, cidx) if tree == 0 else (cidx, added)
                # one step back, so that the connection state is not duplicated on the path
                if P[0, s] >= 0:
                    s = P[0, s]
                    new_solution = True
                elif P[1, g] >= 0:
                    g = P[1, g]
                    new_solution = True
            IS[_NBS] += IS[_NS] + IS[_NG] - before

        if new_solution and _construct_solution(sv, mv, world, r, tl, tr, pb, st, s, g):
            first = IS[_SOLVED] == 0
            IS[_SOLVED] = 1
            if first:
                break
    return _DONE if _finished(st) else _CONTINUE


# ----------------------------------------------------------------------------------------------- Python API


class StrrtStats(NamedTuple):
    """Flat record of one query."""

    status: str
    """Why the search stopped: ``converged`` (grid optimum, bound reached or stalled), ``timeout``,
    ``max_iterations``, ``capacity``; or why it did not start: ``invalid_start``, ``no_goal_time``."""
    solved: bool
    arrival_time: float
    lower_bound: float
    time_bound: float
    iterations: int
    samples: int
    start_tree_size: int
    goal_tree_size: int
    goal_states: int
    num_solutions: int
    state_checks: int
    motion_checks: int
    compute_time_s: float
    first_solution_s: float
    """Wall-clock time until the first solution (``inf`` when unsolved)."""
    first_solution_iterations: int = -1
    """Iterations until the first solution (-1 when unsolved)."""


@dataclass(frozen=True)
class StrrtResult:
    """A planned motion: ``path`` (N, D+1) rows (q, t) with strictly increasing t; empty when unsolved."""

    solved: bool
    path: FloatArray
    arrival_time: float
    goal_index: int
    """Row of ``goals`` that is reached (−1 when unsolved)."""
    stats: StrrtStats

    def grid(self, t0: int) -> FloatArray:
        """The path on the integer time grid from step ``t0`` to the arrival step (see ``to_grid``)."""
        return to_grid(self.path, t0)


def to_grid(path: ArrayLike, t0: int) -> FloatArray:
    """Resample a (N, D+1) path of (q, t) waypoints at t = t0, t0+1, …, ceil(t_arrival) → (T, D).

    Joints are interpolated linearly in time; before the first waypoint the robot holds its start, after
    the last one its goal. The path moves no joint faster than vmax, so neither does any grid step.
    """
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[0] == 0:
        raise ValueError("path must be a non-empty (N, D+1) array")
    q, t = p[:, :-1], p[:, -1]
    t_end = max(int(math.ceil(t[-1] - _EPS)), int(t0))
    times = np.arange(int(t0), t_end + 1, dtype=np.float64)
    out = np.empty((times.shape[0], q.shape[1]), dtype=np.float64)
    for j in range(q.shape[1]):
        out[:, j] = np.interp(times, t, q[:, j])
    if times[-1] >= t[-1] - _EPS:
        out[-1] = q[-1]
    return out


class _FirstClass(CompileResultWAP):
    """A compiled numba function as a first-class function value, with its numba type computed once."""

    def __init__(self, cres: Any) -> None:
        super().__init__(cres)
        self.ftype = types.FunctionType(cres.signature)


@typeof_impl.register(_FirstClass)
def _typeof_first_class(val: _FirstClass, c: Any) -> Any:
    return val.ftype


_FIRST_CLASS: dict[tuple[int, Any, Any], tuple[Any, _FirstClass, _FirstClass]] = {}


def _first_class(valid_state: Any, valid_motion: Any, world: Any, timeline: Any) -> tuple[Any, Any]:
    """The validity functions compiled for the types of world and timeline, as first-class values.

    Compiling them here (from their own on-disk cache when they have ``cache=True``) lets the planner be
    compiled once per signature instead of once per function.
    """
    for fn in (valid_state, valid_motion):
        if not hasattr(fn, "overloads"):
            raise TypeError(f"validity functions must be numba @njit functions, got {fn!r}")
    world_t, tl_t = typeof(world), typeof(timeline)
    key = (id(valid_state), id(valid_motion), (world_t, tl_t))
    hit = _FIRST_CLASS.get(key)
    if hit is not None and hit[0] == (valid_state, valid_motion):
        return hit[1], hit[2]
    vec, i64, f64 = types.float64[::1], types.int64, types.float64
    out = []
    for fn, sig in (
        (valid_state, types.boolean(world_t, i64, vec, f64, tl_t)),
        (valid_motion, types.boolean(world_t, i64, vec, f64, vec, f64, tl_t)),
    ):
        fn.compile(sig)
        out.append(_FirstClass(fn.overloads[sig.args]))
    _FIRST_CLASS[key] = ((valid_state, valid_motion), out[0], out[1])
    return out[0], out[1]


def _as_vector(x: ArrayLike, d: int, name: str) -> FloatArray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(d, float(a))
    if a.shape != (d,):
        raise ValueError(f"{name} must have shape ({d},), got {a.shape}")
    return np.ascontiguousarray(a)


def _allocate(cap: int, d: int) -> tuple[Any, ...]:
    return (
        np.zeros((2, cap, d)),  # Q
        np.zeros((2, cap)),  # T
        np.full((2, cap), -1, np.int64),  # P parent
        np.full(cap, -1, np.int64),  # CONN: start-tree node connected to this goal-tree node
        np.zeros(cap, np.int64),  # NCON: connections in the subtree
        np.zeros(cap, np.int64),  # KIND: 0 inner, 1 old-batch goal, 2 new-batch goal
        np.full(cap, -1, np.int64),  # GIDX: goal configuration of a goal-tree root
        np.zeros((2, cap), np.uint8),  # ALIVE
        np.zeros((2 * cap + 2, d + 1)),  # best path
    )


def _grow(tr: tuple[Any, ...], st_is: NDArray[np.int64], new_cap: int) -> tuple[Any, ...]:
    d = tr[0].shape[2]
    new = _allocate(new_cap, d)
    ns, ng = int(st_is[_NS]), int(st_is[_NG])
    for k in (0, 1, 2, 7):
        new[k][0, :ns] = tr[k][0, :ns]
        new[k][1, :ng] = tr[k][1, :ng]
    for k in (3, 4, 5, 6):
        new[k][:ng] = tr[k][:ng]
    nb = int(st_is[_BEST_LEN])
    new[8][:nb] = tr[8][:nb]
    return new


def plan_strrt(
    q_start: ArrayLike,
    t_start: float,
    goals: ArrayLike,
    vmax: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    valid_state: Any,
    valid_motion: Any,
    world: Any,
    r: int,
    timeline: Any,
    params: StrrtParams | None = None,
    *,
    t_goal_min: float | None = None,
    t_max: float | None = None,
    seed: int = 0,
) -> StrrtResult:
    """Plan a time-optimal motion from (q_start, t_start) to any row of ``goals`` with ST-RRT*.

    ``goals``: (G, D) alternative goal configurations (or one (D,)); ``vmax``: rad per step, per joint or
    one number; ``lower``/``upper``: joint limits. ``valid_state``/``valid_motion`` are numba functions with
    the signatures in the module docstring, called with ``world``, robot index ``r`` and ``timeline``.
    ``t_goal_min``: earliest allowed arrival; ``t_max``: latest (horizon). Same seed, same result (unless
    the wall-clock budget cuts the search).
    """
    p = params or StrrtParams()
    t_wall = time.perf_counter()
    qs = np.ascontiguousarray(np.asarray(q_start, dtype=np.float64))
    if qs.ndim != 1:
        raise ValueError("q_start must be a vector")
    d = qs.shape[0]
    gq = np.asarray(goals, dtype=np.float64)
    gq = np.ascontiguousarray(gq.reshape(1, d) if gq.ndim == 1 else gq)
    if gq.ndim != 2 or gq.shape[1] != d or gq.shape[0] == 0:
        raise ValueError(f"goals must have shape (G, {d})")
    vm = _as_vector(vmax, d, "vmax")
    lo = _as_vector(lower, d, "lower")
    hi = _as_vector(upper, d, "upper")
    if np.any(vm <= 0.0) or np.any(lo > hi):
        raise ValueError("vmax must be positive and lower <= upper")
    iv = 1.0 / vm
    ts = float(t_start)
    t_max_f = math.inf if t_max is None else float(t_max)
    t_gmin = -math.inf if t_goal_min is None else float(t_goal_min)

    goal_rows = np.flatnonzero(np.all((gq >= lo - 1e-12) & (gq <= hi + 1e-12), axis=1))  # within the limits
    gq = np.ascontiguousarray(gq[goal_rows])
    lb_abs = np.maximum(ts + np.max(np.abs(gq - qs) * iv, axis=1), t_gmin)
    gd = np.ascontiguousarray(lb_abs - ts)
    t_lb = float(lb_abs.min()) if goal_rows.size else math.inf

    def result(status: str, path: FloatArray, goal: int, stats_fields: dict[str, Any]) -> StrrtResult:
        solved = path.shape[0] > 0
        arrival = float(path[-1, -1]) if solved else math.inf
        fields: dict[str, Any] = {
            "status": status, "solved": solved, "arrival_time": arrival, "lower_bound": t_lb,
            "time_bound": math.inf, "iterations": 0, "samples": 0, "start_tree_size": 1, "goal_tree_size": 0,
            "goal_states": 0, "num_solutions": int(solved), "state_checks": 1, "motion_checks": 0,
            "compute_time_s": time.perf_counter() - t_wall,
            "first_solution_s": time.perf_counter() - t_wall if solved else math.inf,
        }  # fmt: skip
        fields.update(stats_fields)
        goal_row = int(goal_rows[goal]) if goal >= 0 else -1
        return StrrtResult(solved, path, arrival, goal_row, StrrtStats(**fields))

    empty = np.zeros((0, d + 1))
    if not np.all((qs >= lo - 1e-12) & (qs <= hi + 1e-12)):
        return result("invalid_start", empty, -1, {})
    if not math.isfinite(t_lb) or t_lb > t_max_f + _EPS:  # no goal within the limits, or none in time
        return result("no_goal_time", empty, -1, {})

    sv, mv = _first_class(valid_state, valid_motion, world, timeline)
    r_i = int(r)

    cap = p.initial_capacity
    tr = _allocate(cap, d)
    tr[0][0, 0] = qs
    tr[1][0, 0] = ts
    tr[7][0, 0] = 1
    if not _start_valid(sv, world, r_i, timeline, tr):
        return result("invalid_start", empty, -1, {})

    zero_goal = np.flatnonzero(gd <= 0.0)
    if zero_goal.size:  # already at a goal, and no reason to wait
        return result("converged", np.append(qs, ts).reshape(1, d + 1), int(zero_goal[0]), {"time_bound": ts})

    dim = d + 1
    k_rrt = p.rewire_factor * math.e * (1.0 + 1.0 / dim)
    pf = np.zeros(_N_PF)
    pf[[_RANGE, _TW, _INIT_F, _F_INC, _K_RRT, _APPROX, _GOAL_BIAS]] = [
        p.range, p.time_weight, p.initial_time_bound_factor, p.time_bound_factor_increase, k_rrt,
        p.optimum_approx_factor, p.goal_bias,
    ]  # fmt: skip
    pi = np.zeros(_N_PI, np.int64)
    pi[[_BATCH0, _RATIO, _MAX_TRIES, _UNIFORM, _REWIRE, _INFORMED, _STOP_GRID, _STALL, _GRID]] = [
        p.batch_size, p.goal_state_sample_ratio, p.max_sample_tries, int(p.sample_uniform_for_unbounded_time),
        int(p.rewire), int(p.informed), int(p.stop_at_grid_optimum), p.stall_iterations, int(p.grid_aligned),
    ]  # fmt: skip
    fs = np.zeros(_N_FS)
    fs[_UB] = math.inf
    fs[_OLDF] = fs[_NEWF] = p.initial_time_bound_factor
    fs[_OLD_PROB] = 1.0
    fs[_BEST_T] = math.inf
    fs[_T_LB] = t_lb
    fs[_T_START] = ts
    fs[_T_MAX] = t_max_f if math.isfinite(t_max_f) else ts + max(_NO_HORIZON, 4.0 * float(gd.max()))
    is_ = np.zeros(_N_IS, np.int64)
    is_[_NS] = 1
    is_[_START_NEXT] = 1
    is_[_NBS] = 1
    is_[_BATCH] = p.batch_size
    is_[_FIRST] = 1
    is_[_FORCE_GOAL] = 1
    is_[_BEST_GOAL] = -1
    if ts + float(gd.min()) * p.initial_time_bound_factor >= fs[_T_MAX]:
        is_[_BOUNDED] = 1
        fs[_UB] = fs[_T_MAX]
    pb = (qs, gq, gd, lo, hi, iv, vm)
    scratch = np.zeros((4, d))
    st = (pf, pi, fs, is_, _seed_state(seed), scratch, np.zeros(_KMAX, np.int64), np.zeros(_KMAX))

    _iterate(sv, mv, world, r_i, timeline, tr, pb, st, 0)  # compiles or loads from the cache: not budgeted
    t_wall = time.perf_counter()
    deadline = t_wall + p.time_budget_s
    chunk = 64
    status = "max_iterations"
    first_solution = math.inf
    last_iteration = p.max_iterations
    first_iterations = -1
    while True:
        if is_[_SOLVED] and first_solution == math.inf:
            first_solution = time.perf_counter()
            deadline = min(deadline, first_solution + p.improve_budget_s)
            first_iterations = int(is_[_ITER])
            if p.improve_iterations is not None:
                last_iteration = min(last_iteration, first_iterations + p.improve_iterations)
        left = last_iteration - int(is_[_ITER])
        if left <= 0:
            status = "max_iterations"
            break
        now = time.perf_counter()
        if now >= deadline:
            status = "timeout"
            break
        n = min(chunk, left)
        it0 = int(is_[_ITER])
        code = _iterate(sv, mv, world, r_i, timeline, tr, pb, st, n)
        if code == _DONE:
            status = "converged"
            break
        if code == _GROW:
            if cap >= p.max_nodes:
                status = "capacity"
                break
            cap = min(2 * cap, p.max_nodes)
            tr = _grow(tr, is_, cap)
            is_[_CAP_HIT] = 0
            continue
        # size the next chunk to a quarter of the remaining budget (at least 32, at most 4096 iterations)
        spent = time.perf_counter() - now
        done = max(1, int(is_[_ITER]) - it0)
        per_iter = spent / done
        chunk = int(min(4096, max(32, 0.25 * (deadline - time.perf_counter()) / max(per_iter, 1e-9))))

    solved = bool(is_[_SOLVED])
    if solved and first_solution == math.inf:
        first_solution = time.perf_counter()
        first_iterations = int(is_[_ITER])
    path = tr[8][: int(is_[_BEST_LEN])].copy() if solved else empty
    goal = int(is_[_BEST_GOAL]) if solved else -1
    return result(
        status,
        path,
        goal,
        {
            "time_bound": float(fs[_UB]),
            "iterations": int(is_[_ITER]),
            "samples": int(is_[_SAMPLES]),
            "start_tree_size": int(is_[_NS]),
            "goal_tree_size": int(is_[_NG]),
            "goal_states": int(is_[_N_OLD] + is_[_N_NEW]),
            "num_solutions": int(is_[_NSOL]),
            "state_checks": int(is_[_N_SV]) + 1,
            "motion_checks": int(is_[_N_MV]),
            "first_solution_s": first_solution - t_wall if solved else math.inf,
            "first_solution_iterations": first_iterations if solved else -1,
        },
    )
