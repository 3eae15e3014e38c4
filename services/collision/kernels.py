"""Compiled collision checks on a :class:`~services.collision.world.World` (numba, single core).

Every check is exact on the approximate model: spheres (robots), oriented boxes (obstacles, floor,
objects, held boxes). Conventions: functions named ``*_valid`` return True when *free*; every other
check returns True when something *collides*. A time ``t`` is in trajectory steps.

Order of work per state, cheapest and likeliest first, exiting at the first collision: every robot's
links (distal first) against the static boxes (the floor is one comparison), then self-collision,
then robot pairs. Broad phase: per-state arm bounds (pairs), per-link and per-group bounding spheres,
per-group capsules (segment-segment and point-segment distances), then the spheres themselves, which
are moved to the world frame only when their group is hit. In self and robot–robot checks a group that
covers a capsule geom is that capsule (``grp_cap``): exact, without the spheres' excess; a cylinder's
group must be hit both as its spheres and as the capsule that holds the cylinder (tight around its side).

FK: the Menagerie chain of :mod:`services.kinematics.ur5e` (its ``LOCAL_FRAMES`` and ``JOINT_AXES``,
not a copy of the numbers) in :func:`_fk`: all eight frames in registers, quarter-turn body rotations as
column moves, and a branch-free polynomial :func:`sincos` (the kinematics module's ``link_frames_into``
is the same chain at about twice the cost); a test pins the two together.

Performance note: every check runs inside one loop nest (:func:`_run`) that reads the world's arrays
element by element. In numba each array passed to a function that is not inlined, and each view,
costs reference-count updates that here cost more than the geometry, so the hot path calls only leaf
helpers small enough for LLVM to inline.

Timelines (other robots' planned motions, :class:`Timeline`): for robot ``o``, step ``k`` holds its
joints ``q[o, k]`` and what it holds; past its last step a robot stays at its final state; a robot with
``n_steps[o] == 0`` is not in the world. Between steps the motion is the linear joint interpolation
(what a trajectory on a time grid means here), so at a fractional ``t`` the other robots' joints are
interpolated and their spheres recomputed: exact, not inflated. A robot holds a box at a fractional
``t`` if it holds one at either neighbouring step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from services.collision.spheres import MODE_HELD, MODE_OPEN
from services.collision.world import HELD_LINK, KIND_FLOOR, World
from services.kinematics.ur5e import JOINT_AXES, LOCAL_FRAMES

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_L = np.ascontiguousarray(LOCAL_FRAMES)
_AX = np.ascontiguousarray(JOINT_AXES)
_EPS = 1e-9
_FAST = {"contract", "reassoc", "nsz"}
"""LLVM fast-math flags of the hot path: fused multiply-adds and reordering (errors ~1e-16 relative), no
approximate functions and no NaN/inf assumptions."""
STATIC, PAIRS = 1, 2
"""Bits of :func:`_run`'s ``what``: static boxes and self-collision; robot pairs."""
MOTION_CHUNK = 16
"""States of a motion filled and checked at a time: a blocked motion stops after the first chunk that is hit."""


class Timeline(NamedTuple):
    """The other robots' motions, step by step (``R`` robots, capacity ``T`` steps)."""

    n_steps: IntArray  # (R,) steps stored; 0 = robot absent
    q: Array  # (R, T, 6) joints at each step
    held_on: BoolArray  # (R, T) holds a box at that step
    held_pose: Array  # (R, T, 4, 4) the held box's pose in the EE frame
    held_h: Array  # (R, T, 3) its half extents
    bound: Array  # (R, T, 4) world sphere holding the robot (and its held box) at that step
    step_disp: Array  # (R, T) bound on how far any point of it moves from step k to k + 1
    step_ratio: Array  # (R, T) the same divided by each sphere's step radius (max), k to k + 1


# ------------------------------------------------------------------------------------ leaf helpers


def _signed_permutations(frames: Array) -> tuple[IntArray, Array]:
    """``(perm, sign)`` with ``R[:, c] = sign[c] · e_perm[c]`` for each frame's rotation ``R``.

    Every Menagerie UR5e body rotation is a quarter turn about an axis, so ``M · R`` only moves and
    flips columns of ``M``: no multiplications.
    """
    perm = np.zeros((len(frames), 3), dtype=np.int64)
    sign = np.zeros((len(frames), 3))
    for i, T in enumerate(frames):
        for c in range(3):
            col = T[:3, c]
            k = int(np.argmax(np.abs(col)))
            if abs(abs(col[k]) - 1.0) > 1e-9 or np.abs(np.delete(col, k)).max() > 1e-9:
                raise ValueError(f"frame {i} rotation is not a signed permutation")
            perm[i, c] = k
            sign[i, c] = np.sign(col[k])
    return perm, sign


_PERM, _SIGN = _signed_permutations(_L)


_SIN = (
    -1.66666666666666324348e-01,
    8.33333333332248946124e-03,
    -1.98412698298579493134e-04,
    2.75573137070700676789e-06,
    -2.50507602534068634195e-08,
    1.58969099521155010221e-10,
)
_COS = (
    4.16666666666666019037e-02,
    -1.38888888888741095749e-03,
    2.48015872894767294178e-05,
    -2.75573143513906633035e-07,
    2.08757232129817482790e-09,
    -1.13596475577881948265e-11,
)


@njit(cache=True, fastmath=_FAST)
def sincos(x: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """``(sin x, cos x)``: fdlibm's polynomial kernels after a Cody–Waite reduction to [-π/4, π/4].

    Branch-free, about twice as fast as ``math.sin`` plus ``math.cos`` here (the FK needs six of
    each); within a few 1e-16 of them for joint angles.
    """
    k = math.floor(x * 0.6366197723675814 + 0.5)
    r = (x - k * 1.5707963267948966) - k * 6.123233995736766e-17
    z = r * r
    S = _SIN
    C = _COS
    sr = r + r * z * (S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])))))
    cr = 1.0 - 0.5 * z + z * z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5])))))
    q = int(k) & 3
    swap = (q & 1) == 1
    s = cr if swap else sr
    c = sr if swap else cr
    return (-s if q & 2 else s), (-c if (q + 1) & 2 else c)


@njit(cache=True, fastmath=_FAST, inline="always")
def _fk(Fr: Array, r: int, Q: Array, qi: int) -> None:  # pragma: no cover - compiled
    """All eight link frames of robot ``r`` at joints ``Q[qi, r]``: ``Fr[r, l + 1]`` from ``Fr[r, 0]`` (mount).

    Frame ``l + 1 = l · LOCAL_FRAMES[l]``, then turned by joint ``l - 1`` about its axis (1 ≤ l ≤ 6).
    The local rotations are signed axis permutations (:func:`_signed_permutations`); the running frame
    stays in registers.
    """
    m00, m01, m02, m03 = Fr[r, 0, 0, 0], Fr[r, 0, 0, 1], Fr[r, 0, 0, 2], Fr[r, 0, 0, 3]
    m10, m11, m12, m13 = Fr[r, 0, 1, 0], Fr[r, 0, 1, 1], Fr[r, 0, 1, 2], Fr[r, 0, 1, 3]
    m20, m21, m22, m23 = Fr[r, 0, 2, 0], Fr[r, 0, 2, 1], Fr[r, 0, 2, 2], Fr[r, 0, 2, 3]
    for i in range(8):
        p0 = _L[i, 0, 3]
        p1 = _L[i, 1, 3]
        p2 = _L[i, 2, 3]
        t0 = m00 * p0 + m01 * p1 + m02 * p2 + m03
        t1 = m10 * p0 + m11 * p1 + m12 * p2 + m13
        t2 = m20 * p0 + m21 * p1 + m22 * p2 + m23
        row0 = (m00, m01, m02)
        row1 = (m10, m11, m12)
        row2 = (m20, m21, m22)
        c0, c1, c2 = _PERM[i, 0], _PERM[i, 1], _PERM[i, 2]
        s0, s1, s2 = _SIGN[i, 0], _SIGN[i, 1], _SIGN[i, 2]
        n00, n01, n02 = s0 * row0[c0], s1 * row0[c1], s2 * row0[c2]
        n10, n11, n12 = s0 * row1[c0], s1 * row1[c1], s2 * row1[c2]
        n20, n21, n22 = s0 * row2[c0], s1 * row2[c1], s2 * row2[c2]
        if 1 <= i <= 6:
            sq, cq = sincos(Q[qi, r, i - 1])
            if _AX[i - 1] == 1:  # about y: columns z and x turn
                n02, n00 = cq * n02 + sq * n00, -sq * n02 + cq * n00
                n12, n10 = cq * n12 + sq * n10, -sq * n12 + cq * n10
                n22, n20 = cq * n22 + sq * n20, -sq * n22 + cq * n20
            elif _AX[i - 1] == 2:  # about z: columns x and y turn
                n00, n01 = cq * n00 + sq * n01, -sq * n00 + cq * n01
                n10, n11 = cq * n10 + sq * n11, -sq * n10 + cq * n11
                n20, n21 = cq * n20 + sq * n21, -sq * n20 + cq * n21
            else:  # about x: columns y and z turn
                n01, n02 = cq * n01 + sq * n02, -sq * n01 + cq * n02
                n11, n12 = cq * n11 + sq * n12, -sq * n11 + cq * n12
                n21, n22 = cq * n21 + sq * n22, -sq * n21 + cq * n22
        m00, m01, m02, m03 = n00, n01, n02, t0
        m10, m11, m12, m13 = n10, n11, n12, t1
        m20, m21, m22, m23 = n20, n21, n22, t2
        F = i + 1
        Fr[r, F, 0, 0], Fr[r, F, 0, 1], Fr[r, F, 0, 2], Fr[r, F, 0, 3] = m00, m01, m02, m03
        Fr[r, F, 1, 0], Fr[r, F, 1, 1], Fr[r, F, 1, 2], Fr[r, F, 1, 3] = m10, m11, m12, m13
        Fr[r, F, 2, 0], Fr[r, F, 2, 1], Fr[r, F, 2, 2], Fr[r, F, 2, 3] = m20, m21, m22, m23


@njit(cache=True, fastmath=_FAST)
def _place(Fr: Array, r: int, f: int, src: Array, i: int, dst: Array) -> None:  # pragma: no cover
    """``dst[r, i] = Fr[r, f] · src[r, i]`` for spheres ``(x, y, z, radius)``."""
    x = src[r, i, 0]
    y = src[r, i, 1]
    z = src[r, i, 2]
    for a in range(3):
        dst[r, i, a] = Fr[r, f, a, 0] * x + Fr[r, f, a, 1] * y + Fr[r, f, a, 2] * z + Fr[r, f, a, 3]
    dst[r, i, 3] = src[r, i, 3]


@njit(cache=True, fastmath=_FAST)
def _ss(A: Array, ra: int, ia: int, B: Array, rb: int, ib: int) -> bool:  # pragma: no cover - compiled
    """Whether spheres ``A[ra, ia]`` and ``B[rb, ib]`` overlap."""
    dx = A[ra, ia, 0] - B[rb, ib, 0]
    dy = A[ra, ia, 1] - B[rb, ib, 1]
    dz = A[ra, ia, 2] - B[rb, ib, 2]
    rr = A[ra, ia, 3] + B[rb, ib, 3]
    return dx * dx + dy * dy + dz * dz < rr * rr


@njit(cache=True, fastmath=_FAST)
def _sb(S: Array, r: int, i: int, bc: Array, bR: Array, bh: Array, b: int) -> bool:  # pragma: no cover
    """Whether sphere ``S[r, i]`` overlaps box ``b`` of (centres, axes as columns, half extents)."""
    dx = S[r, i, 0] - bc[b, 0]
    dy = S[r, i, 1] - bc[b, 1]
    dz = S[r, i, 2] - bc[b, 2]
    d2 = 0.0
    for a in range(3):
        u = bR[b, 0, a] * dx + bR[b, 1, a] * dy + bR[b, 2, a] * dz
        h = bh[b, a]
        if u > h:
            d2 += (u - h) * (u - h)
        elif u < -h:
            d2 += (u + h) * (u + h)
    rad = S[r, i, 3]
    return d2 < rad * rad


@njit(cache=True)
def _bb(
    ac: Array, aR: Array, ah: Array, a: int, bc: Array, bR: Array, bh: Array, b: int
) -> bool:  # pragma: no cover - compiled
    """Whether box ``a`` of the first arrays overlaps box ``b`` of the second (separating axes, 15)."""
    C = np.empty((3, 3))
    A = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = aR[a, 0, i] * bR[b, 0, j] + aR[a, 1, i] * bR[b, 1, j] + aR[a, 2, i] * bR[b, 2, j]
            A[i, j] = abs(C[i, j]) + _EPS
    d0 = bc[b, 0] - ac[a, 0]
    d1 = bc[b, 1] - ac[a, 1]
    d2 = bc[b, 2] - ac[a, 2]
    t = np.empty(3)
    for i in range(3):
        t[i] = aR[a, 0, i] * d0 + aR[a, 1, i] * d1 + aR[a, 2, i] * d2
    for i in range(3):
        if abs(t[i]) > ah[a, i] + bh[b, 0] * A[i, 0] + bh[b, 1] * A[i, 1] + bh[b, 2] * A[i, 2]:
            return False
    for j in range(3):
        proj = t[0] * C[0, j] + t[1] * C[1, j] + t[2] * C[2, j]
        if abs(proj) > ah[a, 0] * A[0, j] + ah[a, 1] * A[1, j] + ah[a, 2] * A[2, j] + bh[b, j]:
            return False
    for i in range(3):
        i1 = (i + 1) % 3
        i2 = (i + 2) % 3
        for j in range(3):
            j1 = (j + 1) % 3
            j2 = (j + 2) % 3
            ra = ah[a, i1] * A[i2, j] + ah[a, i2] * A[i1, j]
            rb = bh[b, j1] * A[i, j2] + bh[b, j2] * A[i, j1]
            if abs(t[i2] * C[i1, j] - t[i1] * C[i2, j]) > ra + rb:
                return False
    return True


@njit(cache=True, inline="always")
def _ensure(
    Fr: Array, sph: Array, wsph: Array, gs: IntArray, gl: IntArray, placed: IntArray, r: int, g: int, st: int
) -> None:  # pragma: no cover - compiled
    """Move group ``g``'s spheres to the world frame unless done for this state (stamp ``st``)."""
    if placed[r, g] != st:
        f = gl[r, g] + 1
        for s in range(gs[r, g], gs[r, g + 1]):
            _place(Fr, r, f, sph, s, wsph)
        placed[r, g] = st


@njit(cache=True)
def _held_box(
    Fr: Array, ee: Array, hT: Array, hh: Array, ih: int, r: int, hc: Array, hR: Array, hw: Array
) -> None:  # pragma: no cover - compiled
    """World box of robot ``r`` holding ``hT[ih, r]`` (EE frame), half extents ``hh[ih, r]``."""
    M = np.empty((3, 4))
    for a in range(3):
        for c in range(4):
            M[a, c] = Fr[r, 8, a, 0] * ee[r, 0, c] + Fr[r, 8, a, 1] * ee[r, 1, c] + Fr[r, 8, a, 2] * ee[r, 2, c]
        M[a, 3] += Fr[r, 8, a, 3]
    for a in range(3):
        for c in range(3):
            hR[r, a, c] = M[a, 0] * hT[ih, r, 0, c] + M[a, 1] * hT[ih, r, 1, c] + M[a, 2] * hT[ih, r, 2, c]
        hc[r, a] = M[a, 0] * hT[ih, r, 0, 3] + M[a, 1] * hT[ih, r, 1, 3] + M[a, 2] * hT[ih, r, 2, 3] + M[a, 3]
        hw[r, a] = hh[ih, r, a]


@njit(cache=True)
def _box_vs_robot(
    Fr: Array,
    sph: Array,
    wsph: Array,
    wl: Array,
    wg: Array,
    lg: IntArray,
    gs: IntArray,
    gl: IntArray,
    gm: IntArray,
    off: int,
    placed: IntArray,
    st: int,
    r: int,
    max_link: int,
    bc: Array,
    bR: Array,
    bh: Array,
    b: int,
) -> bool:  # pragma: no cover - compiled
    """Whether box ``b`` hits robot ``r``'s links ``<= max_link`` (placed; groups of mode ``off`` left out)."""
    for link in range(max_link + 1):
        if wl[r, link, 3] <= 0.0 or not _sb(wl, r, link, bc, bR, bh, b):
            continue
        for g in range(lg[r, link], lg[r, link + 1]):
            if gm[r, g] == off or not _sb(wg, r, g, bc, bR, bh, b):
                continue
            _ensure(Fr, sph, wsph, gs, gl, placed, r, g, st)
            for s in range(gs[r, g], gs[r, g + 1]):
                if _sb(wsph, r, s, bc, bR, bh, b):
                    return True
    return False


@njit(cache=True, fastmath=_FAST)
def _place_groups(
    Fr: Array, gbd: Array, wg: Array, seg: Array, wseg: Array, gl: IntArray, n: int, r: int
) -> None:  # pragma: no cover - compiled
    """World bounding spheres and segments of robot ``r``'s ``n`` groups."""
    for g in range(n):
        f = gl[r, g] + 1
        _place(Fr, r, f, gbd, g, wg)
        for e in range(2):
            x = seg[r, g, e, 0]
            y = seg[r, g, e, 1]
            z = seg[r, g, e, 2]
            for a in range(3):
                wseg[r, g, e, a] = Fr[r, f, a, 0] * x + Fr[r, f, a, 1] * y + Fr[r, f, a, 2] * z + Fr[r, f, a, 3]


@njit(cache=True, fastmath=_FAST)
def _pt_seg_d2(S: Array, r: int, i: int, W: Array, rb: int, g: int) -> float:  # pragma: no cover
    """Squared distance from the centre of sphere ``S[r, i]`` to segment ``W[rb, g]``."""
    px = S[r, i, 0] - W[rb, g, 0, 0]
    py = S[r, i, 1] - W[rb, g, 0, 1]
    pz = S[r, i, 2] - W[rb, g, 0, 2]
    dx = W[rb, g, 1, 0] - W[rb, g, 0, 0]
    dy = W[rb, g, 1, 1] - W[rb, g, 0, 1]
    dz = W[rb, g, 1, 2] - W[rb, g, 0, 2]
    dd = dx * dx + dy * dy + dz * dz
    u = (px * dx + py * dy + pz * dz) / dd if dd > 1e-18 else 0.0
    u = min(max(u, 0.0), 1.0)
    ex = px - u * dx
    ey = py - u * dy
    ez = pz - u * dz
    return ex * ex + ey * ey + ez * ez


@njit(cache=True, fastmath=_FAST)
def _seg_seg_d2(W: Array, ra: int, ga: int, rb: int, gb: int) -> float:  # pragma: no cover - compiled
    """Squared distance between segments ``W[ra, ga]`` and ``W[rb, gb]`` (Ericson, RTCD 5.1.9)."""
    d1x = W[ra, ga, 1, 0] - W[ra, ga, 0, 0]
    d1y = W[ra, ga, 1, 1] - W[ra, ga, 0, 1]
    d1z = W[ra, ga, 1, 2] - W[ra, ga, 0, 2]
    d2x = W[rb, gb, 1, 0] - W[rb, gb, 0, 0]
    d2y = W[rb, gb, 1, 1] - W[rb, gb, 0, 1]
    d2z = W[rb, gb, 1, 2] - W[rb, gb, 0, 2]
    rx = W[ra, ga, 0, 0] - W[rb, gb, 0, 0]
    ry = W[ra, ga, 0, 1] - W[rb, gb, 0, 1]
    rz = W[ra, ga, 0, 2] - W[rb, gb, 0, 2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-18
    if a <= eps and e <= eps:
        return rx * rx + ry * ry + rz * rz
    if a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    x = rx + d1x * s - d2x * t
    y = ry + d1y * s - d2y * t
    z = rz + d1z * s - d2z * t
    return x * x + y * y + z * z


@njit(cache=True, fastmath=_FAST, inline="always")
def _groups_hit(
    Fr: Array,
    sph: Array,
    wsph: Array,
    gs: IntArray,
    gl: IntArray,
    placed: IntArray,
    st: int,
    wseg: Array,
    rho: Array,
    cap: Array,
    exact: BoolArray,
    d2: float,
    ra: int,
    ga: int,
    rb: int,
    gb: int,
) -> bool:  # pragma: no cover - compiled
    """Whether group ``ga`` of robot ``ra`` hits group ``gb`` of robot ``rb`` (segments placed, ``d2`` apart).

    Each test below is necessary for the geoms to touch, so a hit needs all that apply: the two capsules
    holding the geoms (``cap``), each exact capsule against the other group's spheres, and, when neither
    capsule is exact, sphere pairs (after each sphere of ``ga`` against ``gb``'s capsule bound) and each
    capsule against the other group's spheres.
    """
    ca = cap[ra, ga]
    cb = cap[rb, gb]
    if ca > 0.0 and cb > 0.0:
        if d2 >= (ca + cb) * (ca + cb):
            return False
        if exact[ra, ga] and exact[rb, gb]:
            return True
    if ca > 0.0 and not _capsule_hits_spheres(Fr, sph, wsph, gs, gl, placed, st, wseg, ca, ra, ga, rb, gb):
        return False
    if cb > 0.0 and not _capsule_hits_spheres(Fr, sph, wsph, gs, gl, placed, st, wseg, cb, rb, gb, ra, ga):
        return False
    if (ca > 0.0 and exact[ra, ga]) or (cb > 0.0 and exact[rb, gb]):
        return True
    _ensure(Fr, sph, wsph, gs, gl, placed, ra, ga, st)
    _ensure(Fr, sph, wsph, gs, gl, placed, rb, gb, st)
    for x in range(gs[ra, ga], gs[ra, ga + 1]):
        if _pt_seg_d2(wsph, ra, x, wseg, rb, gb) >= (wsph[ra, x, 3] + rho[rb, gb]) ** 2:
            continue
        for y in range(gs[rb, gb], gs[rb, gb + 1]):
            if _ss(wsph, ra, x, wsph, rb, y):
                return True
    return False


@njit(cache=True, fastmath=_FAST, inline="always")
def _capsule_hits_spheres(
    Fr: Array,
    sph: Array,
    wsph: Array,
    gs: IntArray,
    gl: IntArray,
    placed: IntArray,
    st: int,
    wseg: Array,
    c: float,
    rc: int,
    gc: int,
    rs: int,
    gsph: int,
) -> bool:  # pragma: no cover - compiled
    """Whether the capsule of radius ``c`` on group ``gc``'s segment overlaps a sphere of group ``gsph``."""
    _ensure(Fr, sph, wsph, gs, gl, placed, rs, gsph, st)
    for x in range(gs[rs, gsph], gs[rs, gsph + 1]):
        if _pt_seg_d2(wsph, rs, x, wseg, rc, gc) < (wsph[rs, x, 3] + c) ** 2:
            return True
    return False


# ------------------------------------------------------------------------------------------- core


@njit(cache=True, fastmath=_FAST)
def _run(
    world: World,
    Q: Array,
    T: Array,
    present: BoolArray,
    hon: BoolArray,
    hT: Array,
    hh: Array,
    focus: int,
    what: int,
    stop_first: bool,
    out: BoolArray,
) -> int:  # pragma: no cover - compiled
    """Check states ``Q`` ``(n, R, 6)`` at times ``T``; ``out[i]`` = state ``i`` collides.

    ``present``/``hon`` ``(n or 1, R)``: which robots exist and hold a box (``hT`` ``(n or 1, R, 4,
    4)`` in the EE frame, ``hh`` half extents). ``focus``: ``-1`` checks every robot, else only robot
    ``focus`` (its static boxes, self, and pairs that include it). ``what``: bits :data:`STATIC`,
    :data:`PAIRS`. With ``stop_first`` the loop ends at the first colliding state. Returns the first
    colliding index, or -1.
    """
    Fr = world.frames
    sph = world.sph
    wsph = world.wsph
    gbd = world.grp_bound
    wg = world.wgrp
    seg = world.grp_seg
    chain = world.grp_chain
    rho = world.grp_rho
    cap = world.grp_cap
    exact = world.grp_exact
    wseg = world.wseg
    sstamp = world.seg_stamp
    ngrp = world.n_grp
    lbd = world.link_bound
    wl = world.wlink
    lg = world.link_grp
    gs = world.grp_start
    gl = world.grp_link
    gm = world.grp_mode
    spairs = world.self_pairs
    nself = world.n_self
    bc = world.box_c
    bR = world.box_rot
    bh = world.box_h
    bon = world.box_on
    bt0 = world.box_t0
    bt1 = world.box_t1
    minl = world.box_min_link
    bk = world.box_kind
    bsph = world.box_sphere.reshape((1, world.box_c.shape[0], 4))
    ee = world.ee_flange
    placed = world.placed
    hc = world.held_c
    hR = world.held_rot
    hw = world.held_hw
    hnow = world.held_now
    sh = world.shoulder
    R = world.n_robots
    nb = bc.shape[0]
    first = -1
    act = np.empty((R, nb), dtype=np.int64)  # per robot: the boxes present at t within its reach
    n_act = np.zeros(R, dtype=np.int64)
    t_act = np.nan
    off = np.empty(R, dtype=np.int64)  # per robot, the group mode that does not count in this state
    for i in range(Q.shape[0]):
        world.stamp[0] += 1
        st = world.stamp[0]
        t = T[i] if T.shape[0] > 1 else T[0]
        if t != t_act:
            _active_boxes(world, t, act, n_act)
            t_act = t
        ip = i if present.shape[0] > 1 else 0
        ih = i if hon.shape[0] > 1 else 0
        for r in range(R):
            off[r] = MODE_OPEN if hon[ih, r] else MODE_HELD
        hit = False
        # --- kinematics, each link (distal first) against the static boxes; then the held box
        for rr in range(R):
            r = (rr + focus) % R if focus >= 0 else rr  # the focus robot first: the others are only placed
            hnow[r] = False
            if not present[ip, r]:
                continue
            check = (what & STATIC) != 0 and (focus < 0 or focus == r)
            _fk(Fr, r, Q, i)
            for li in range(8):
                link = 7 - li  # the far end of the arm first: it hits things most often
                if lbd[r, link, 3] <= 0.0:
                    wl[r, link, 3] = -1.0
                    continue
                _place(Fr, r, link + 1, lbd, link, wl)
                if not check:
                    continue
                groups_done = False
                for k in range(n_act[r]):
                    b = act[r, k]
                    if minl[r, b] > link:
                        continue
                    floor = bk[b] == KIND_FLOOR  # an axis-aligned slab under z = top, kilometres wide
                    top = bc[b, 2] + bh[b, 2]
                    if floor:
                        if wl[r, link, 2] - wl[r, link, 3] >= top:
                            continue
                    elif not _ss(wl, r, link, bsph, 0, b) or not _sb(wl, r, link, bc, bR, bh, b):
                        continue
                    if not groups_done:
                        for g in range(lg[r, link], lg[r, link + 1]):
                            _place(Fr, r, link + 1, gbd, g, wg)
                        groups_done = True
                    for g in range(lg[r, link], lg[r, link + 1]):
                        if gm[r, g] == off[r]:
                            continue
                        if floor:
                            if wg[r, g, 2] - wg[r, g, 3] >= top:
                                continue
                            if chain[r, g]:
                                # equal spheres on a line: the lowest is an end one; move only those two
                                s0 = gs[r, g]
                                s1 = gs[r, g + 1] - 1
                                _place(Fr, r, link + 1, sph, s0, wsph)
                                _place(Fr, r, link + 1, sph, s1, wsph)
                                if wsph[r, s0, 2] - wsph[r, s0, 3] < top or wsph[r, s1, 2] - wsph[r, s1, 3] < top:
                                    hit = True
                                    break
                                continue
                        elif not _sb(wg, r, g, bc, bR, bh, b):
                            continue
                        _ensure(Fr, sph, wsph, gs, gl, placed, r, g, st)
                        for s in range(gs[r, g], gs[r, g + 1]):
                            if (wsph[r, s, 2] - wsph[r, s, 3] < top) if floor else _sb(wsph, r, s, bc, bR, bh, b):
                                hit = True
                                break
                        if hit:
                            break
                    if hit:
                        break
                if hit:
                    break
            if hit:
                break
            if hon[ih, r]:
                _held_box(Fr, ee, hT, hh, ih, r, hc, hR, hw)
                hnow[r] = True
                if check:
                    for b in range(nb):
                        if minl[r, b] > HELD_LINK or not bon[b] or t < bt0[b] or t > bt1[b]:
                            continue
                        if _bb(hc, hR, hw, r, bc, bR, bh, b):
                            hit = True
                            break
                    if hit:
                        break
        # --- self-collision (group pairs MuJoCo checks) and the held box against the own arm
        if not hit and (what & STATIC) != 0:
            for r in range(R):
                if not present[ip, r] or (focus >= 0 and focus != r):
                    continue
                if sstamp[r] != st:
                    _place_groups(Fr, gbd, wg, seg, wseg, gl, ngrp[r], r)
                    sstamp[r] = st
                for p in range(nself[r]):
                    ga = spairs[r, p, 0]
                    gb = spairs[r, p, 1]
                    if gm[r, ga] == off[r] or gm[r, gb] == off[r] or not _ss(wg, r, ga, wg, r, gb):
                        continue
                    d2 = _seg_seg_d2(wseg, r, ga, r, gb)
                    if d2 >= (rho[r, ga] + rho[r, gb]) ** 2:
                        continue
                    if _groups_hit(Fr, sph, wsph, gs, gl, placed, st, wseg, rho, cap, exact, d2, r, ga, r, gb):
                        hit = True
                        break
                if hit:
                    break
                # link 6 (wrist 3 and the tool) is rigid with the held box: not tested against it
                if hnow[r] and _box_vs_robot(
                    Fr, sph, wsph, wl, wg, lg, gs, gl, gm, off[r], placed, st, r, 5, hc, hR, hw, r
                ):
                    hit = True
                    break
        # --- robot pairs
        if not hit and (what & PAIRS) != 0:
            for a in range(R):
                if not present[ip, a]:
                    continue
                for b in range(a + 1, R):
                    if not present[ip, b] or (focus >= 0 and a != focus and b != focus):
                        continue
                    # this state's arm bounds (around the shoulders), held boxes included
                    ra = _arm_radius(wl, sh, a)
                    rb = _arm_radius(wl, sh, b)
                    if hnow[a]:
                        ra = max(ra, _dist3(hc, a, sh, a) + _norm3(hw, a))
                    if hnow[b]:
                        rb = max(rb, _dist3(hc, b, sh, b) + _norm3(hw, b))
                    if _dist3(sh, a, sh, b) >= ra + rb:
                        continue
                    for x in (a, b):
                        if sstamp[x] != st:
                            _place_groups(Fr, gbd, wg, seg, wseg, gl, ngrp[x], x)
                            sstamp[x] = st
                    for la in range(8):  # links of a beyond b's arm bound cannot touch b
                        if wl[a, la, 3] <= 0.0 or _link_to_point(wl, a, la, sh, b) >= wl[a, la, 3] + rb:
                            continue
                        for lb in range(8):
                            if wl[b, lb, 3] <= 0.0 or not _ss(wl, a, la, wl, b, lb):
                                continue
                            for ga in range(lg[a, la], lg[a, la + 1]):
                                if gm[a, ga] == off[a] or not _ss(wg, a, ga, wl, b, lb):
                                    continue
                                for gb in range(lg[b, lb], lg[b, lb + 1]):
                                    if gm[b, gb] == off[b] or not _ss(wg, a, ga, wg, b, gb):
                                        continue
                                    d2 = _seg_seg_d2(wseg, a, ga, b, gb)
                                    if d2 >= (rho[a, ga] + rho[b, gb]) ** 2:
                                        continue
                                    if _groups_hit(
                                        Fr, sph, wsph, gs, gl, placed, st, wseg, rho, cap, exact, d2, a, ga, b, gb
                                    ):
                                        hit = True
                                        break
                                if hit:
                                    break
                            if hit:
                                break
                        if hit:
                            break
                    if not hit and hnow[a]:
                        hit = _box_vs_robot(
                            Fr, sph, wsph, wl, wg, lg, gs, gl, gm, off[b], placed, st, b, 7, hc, hR, hw, a
                        )
                    if not hit and hnow[b]:
                        hit = _box_vs_robot(
                            Fr, sph, wsph, wl, wg, lg, gs, gl, gm, off[a], placed, st, a, 7, hc, hR, hw, b
                        )
                    if not hit and hnow[a] and hnow[b]:
                        hit = _bb(hc, hR, hw, a, hc, hR, hw, b)
                    if hit:
                        break
                if hit:
                    break
        out[i] = hit
        if hit:
            if first < 0:
                first = i
            if stop_first:
                return first
    return first


@njit(cache=True)
def _arm_radius(wl: Array, sh: Array, r: int) -> float:  # pragma: no cover - compiled
    """Radius around robot ``r``'s shoulder point holding its placed link bounds."""
    out = 0.0
    for link in range(8):
        if wl[r, link, 3] > 0.0:
            dx = wl[r, link, 0] - sh[r, 0]
            dy = wl[r, link, 1] - sh[r, 1]
            dz = wl[r, link, 2] - sh[r, 2]
            out = max(out, math.sqrt(dx * dx + dy * dy + dz * dz) + wl[r, link, 3])
    return out


@njit(cache=True)
def _active_boxes(world: World, t: float, act: IntArray, n_act: IntArray) -> None:  # pragma: no cover
    """Per robot, the static boxes present at ``t`` that its arm can reach (robot's own ignores out)."""
    for r in range(world.n_robots):
        n = 0
        for b in range(world.box_c.shape[0]):
            if not world.box_on[b] or t < world.box_t0[b] or t > world.box_t1[b]:
                continue
            if world.box_min_link[r, b] >= 8:
                continue
            rad = math.sqrt(world.box_h[b, 0] ** 2 + world.box_h[b, 1] ** 2 + world.box_h[b, 2] ** 2)
            if _dist3(world.box_c, b, world.shoulder, r) >= rad + world.reach[r]:
                continue
            act[r, n] = b
            n += 1
        n_act[r] = n


@njit(cache=True)
def _dist3(A: Array, i: int, B: Array, j: int) -> float:  # pragma: no cover - compiled
    dx = A[i, 0] - B[j, 0]
    dy = A[i, 1] - B[j, 1]
    dz = A[i, 2] - B[j, 2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def _link_to_point(wl: Array, r: int, link: int, P: Array, i: int) -> float:  # pragma: no cover - compiled
    """Distance from the centre of link bound ``wl[r, link]`` to point ``P[i]``."""
    dx = wl[r, link, 0] - P[i, 0]
    dy = wl[r, link, 1] - P[i, 1]
    dz = wl[r, link, 2] - P[i, 2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def _norm3(A: Array, i: int) -> float:  # pragma: no cover - compiled
    return math.sqrt(A[i, 0] * A[i, 0] + A[i, 1] * A[i, 1] + A[i, 2] * A[i, 2])


# ---------------------------------------------------------------------------------------- checks


@njit(cache=True)
def _one(world: World, r: int, q: Array) -> Array:  # pragma: no cover - compiled
    """``(1, R, 6)`` states with robot ``r`` at ``q`` (others zero)."""
    Q = np.zeros((1, world.n_robots, 6))
    for j in range(6):
        Q[0, r, j] = q[j]
    return Q


@njit(cache=True)
def _only(world: World, r1: int, r2: int) -> BoolArray:  # pragma: no cover - compiled
    """``(1, R)`` presence: robots ``r1`` and ``r2`` (``-1``: none)."""
    present = np.zeros((1, world.n_robots), dtype=np.bool_)
    present[0, r1] = True
    if r2 >= 0:
        present[0, r2] = True
    return present


@njit(cache=True)
def _own_held(world: World) -> tuple[BoolArray, Array, Array]:  # pragma: no cover - compiled
    R = world.n_robots
    return world.held_on.reshape((1, R)), world.held_pose.reshape((1, R, 4, 4)), world.held_h.reshape((1, R, 3))


@njit(cache=True)
def world_frames(world: World, r: int, q: Array) -> Array:  # pragma: no cover - compiled
    """``(8, 4, 4)`` world poses of robot ``r``'s link frames at joints ``q``."""
    Q = _one(world, r, q)
    _fk(world.frames, r, Q, 0)
    out = np.zeros((8, 4, 4))
    for i in range(8):
        for a in range(3):
            for c in range(4):
                out[i, a, c] = world.frames[r, i + 1, a, c]
        out[i, 3, 3] = 1.0
    return out


@njit(cache=True)
def robot_spheres(world: World, r: int, q: Array) -> Array:  # pragma: no cover - compiled
    """``(S_r, 4)`` world spheres of robot ``r`` at joints ``q``."""
    Q = _one(world, r, q)
    _fk(world.frames, r, Q, 0)
    out = np.empty((world.n_sph[r], 4))
    for g in range(world.n_grp[r]):
        f = world.grp_link[r, g] + 1
        for s in range(world.grp_start[r, g], world.grp_start[r, g + 1]):
            _place(world.frames, r, f, world.sph, s, world.wsph)
            for a in range(4):
                out[s, a] = world.wsph[r, s, a]
    return out


@njit(cache=True)
def held_box_world(world: World, r: int, q: Array) -> Array:  # pragma: no cover - compiled
    """World 4×4 pose of the box robot ``r`` holds (``world.held_pose[r]``) at joints ``q``."""
    Q = _one(world, r, q)
    _fk(world.frames, r, Q, 0)
    _, hT, hh = _own_held(world)
    _held_box(world.frames, world.ee_flange, hT, hh, 0, r, world.held_c, world.held_rot, world.held_hw)
    out = np.eye(4)
    for a in range(3):
        for c in range(3):
            out[a, c] = world.held_rot[r, a, c]
        out[a, 3] = world.held_c[r, a]
    return out


@njit(cache=True)
def robot_vs_static(world: World, r: int, q: Array, t: float = 0.0) -> bool:  # pragma: no cover
    """Whether robot ``r`` at ``q`` (with its held box, if any) hits a static box or itself at time ``t``."""
    hon, hT, hh = _own_held(world)
    out = np.zeros(1, dtype=np.bool_)
    T = np.full(1, t)
    return _run(world, _one(world, r, q), T, _only(world, r, -1), hon, hT, hh, r, STATIC, True, out) >= 0


@njit(cache=True)
def robot_vs_robot(world: World, r1: int, q1: Array, r2: int, q2: Array) -> bool:  # pragma: no cover
    """Whether robots ``r1`` at ``q1`` and ``r2`` at ``q2`` (with their held boxes) hit each other."""
    Q = _one(world, r1, q1)
    for j in range(6):
        Q[0, r2, j] = q2[j]
    hon, hT, hh = _own_held(world)
    out = np.zeros(1, dtype=np.bool_)
    return _run(world, Q, np.zeros(1), _only(world, r1, r2), hon, hT, hh, -1, PAIRS, True, out) >= 0


@njit(cache=True)
def held_vs_static(world: World, r: int, q: Array, t: float = 0.0) -> bool:  # pragma: no cover
    """Whether robot ``r``'s held box at joints ``q`` hits a static box (False when it holds none)."""
    if not world.held_on[r]:
        return False
    H = held_box_world(world, r, q)
    c = np.empty((1, 3))
    Rm = np.empty((1, 3, 3))
    h = np.empty((1, 3))
    for a in range(3):
        c[0, a] = H[a, 3]
        h[0, a] = world.held_h[r, a]
        for k in range(3):
            Rm[0, a, k] = H[a, k]
    for b in range(world.box_c.shape[0]):
        if world.box_min_link[r, b] > HELD_LINK or not world.box_on[b]:
            continue
        if not world.box_t0[b] <= t <= world.box_t1[b]:
            continue
        if _bb(c, Rm, h, 0, world.box_c, world.box_rot, world.box_h, b):
            return True
    return False


@njit(cache=True, nogil=True)
def check_batch(world: World, qs_all: Array, t: float = 0.0) -> BoolArray:  # pragma: no cover - compiled
    """``(n,)`` collision flags of full states ``qs_all`` ``(n, R, 6)`` (True = colliding).

    Static boxes present at time ``t``, self-collision and every robot pair, with the world's held boxes.
    """
    n = qs_all.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    present = np.ones((1, world.n_robots), dtype=np.bool_)
    hon, hT, hh = _own_held(world)
    _run(world, qs_all, np.full(1, t), present, hon, hT, hh, -1, STATIC | PAIRS, False, out)
    return out


@njit(cache=True)
def check_state(world: World, qs: Array, t: float = 0.0) -> bool:  # pragma: no cover - compiled
    """Whether the full state ``qs`` ``(R, 6)`` collides (see :func:`check_batch`)."""
    return check_batch(world, qs.reshape((1, qs.shape[0], 6)), t)[0]


# ------------------------------------------------------------------------------------- timelines


@njit(cache=True)
def _mul(A: Array, B: Array) -> Array:  # pragma: no cover - compiled
    """``A · B`` for 4×4 poses (no BLAS: numba's ``@`` needs SciPy)."""
    out = np.zeros((4, 4))
    for r in range(4):
        for c in range(4):
            out[r, c] = A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c] + A[r, 3] * B[3, c]
    return out


@njit(cache=True)
def _held_lever(world: World, r: int, T_rel: Array, h: Array) -> tuple[float, float]:  # pragma: no cover
    """(distance bound of the held box's points from the flange origin, its smallest half extent)."""
    E = _mul(world.ee_flange[r], T_rel)
    ext = math.sqrt(E[0, 3] ** 2 + E[1, 3] ** 2 + E[2, 3] ** 2) + math.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2)
    return ext, max(min(h[0], min(h[1], h[2])), 1e-3)


@njit(cache=True)
def _held_disp(world: World, r: int, q_a: Array, q_b: Array, ext: float) -> float:  # pragma: no cover
    """Bound on how far a held-box point moves between joints ``q_a`` and ``q_b``."""
    d = 0.0
    for j in range(6):
        lev = ext
        for i in range(j + 2, 8):
            lev += world.chain[i]
        d += abs(q_b[j] - q_a[j]) * lev
    return d


@njit(cache=True)
def _fill_inputs(
    world: World,
    tl: Timeline,
    r: int,
    q: Array,
    t: float,
    i: int,
    Q: Array,
    present: BoolArray,
    hon: BoolArray,
    hT: Array,
    hh: Array,
) -> None:  # pragma: no cover - compiled
    """Row ``i`` of :func:`_run`'s inputs: robot ``r`` at ``q``, the others at their timeline state at ``t``."""
    R = world.n_robots
    for j in range(6):
        Q[i, r, j] = q[j]
    present[i, r] = True
    hon[i, r] = world.held_on[r]
    if world.held_on[r]:
        hT[i, r] = world.held_pose[r]
        hh[i, r] = world.held_h[r]
    # robot r's reach (plus its held box) against each other robot's bound over the step around t
    my = world.reach[r]
    if world.held_on[r]:
        ext, _ = _held_lever(world, r, world.held_pose[r], world.held_h[r])
        tot = ext
        for k in range(2, 8):
            tot += world.chain[k]
        my = max(my, tot)
    for o in range(R):
        present[i, o] = o == r
        if o == r:
            continue
        n = tl.n_steps[o]
        if n == 0:
            continue
        k = int(math.floor(t))
        if k < 0:
            k = 0
        alpha = t - k
        if k >= n - 1:
            k = n - 1
            alpha = 0.0
        rad = tl.bound[o, k, 3] + (tl.step_disp[o, k] if alpha > 0.0 else 0.0)
        dx = tl.bound[o, k, 0] - world.shoulder[r, 0]
        dy = tl.bound[o, k, 1] - world.shoulder[r, 1]
        dz = tl.bound[o, k, 2] - world.shoulder[r, 2]
        if dx * dx + dy * dy + dz * dz >= (rad + my) ** 2:
            continue
        present[i, o] = True
        for j in range(6):
            v = tl.q[o, k, j]
            Q[i, o, j] = v + alpha * (tl.q[o, k + 1, j] - v) if alpha > 0.0 else v
        kh = k
        held = tl.held_on[o, k]
        if not held and alpha > 0.0 and tl.held_on[o, k + 1]:
            held = True
            kh = k + 1
        hon[i, o] = held
        if held:
            hT[i, o] = tl.held_pose[o, kh]
            hh[i, o] = tl.held_h[o, kh]


@njit(cache=True)
def _inputs(world: World, n: int) -> tuple[Array, BoolArray, BoolArray, Array, Array, Array]:  # pragma: no cover
    R = world.n_robots
    return (
        np.zeros((n, R, 6)),
        np.zeros((n, R), dtype=np.bool_),
        np.zeros((n, R), dtype=np.bool_),
        np.zeros((n, R, 4, 4)),
        np.zeros((n, R, 3)),
        np.zeros(n),
    )


@njit(cache=True)
def state_valid(world: World, r: int, q: Array, t: float, timeline: Timeline) -> bool:  # pragma: no cover
    """Whether robot ``r`` at ``q`` (with its held box) is free at time ``t``: static, self, timeline."""
    Q, present, hon, hT, hh, T = _inputs(world, 1)
    _fill_inputs(world, timeline, r, q, t, 0, Q, present, hon, hT, hh)
    T[0] = t
    out = np.zeros(1, dtype=np.bool_)
    return _run(world, Q, T, present, hon, hT, hh, r, STATIC | PAIRS, True, out) < 0


@njit(cache=True)
def motion_substeps(
    world: World, r: int, q_a: Array, t_a: float, q_b: Array, t_b: float, timeline: Timeline
) -> int:  # pragma: no cover - compiled
    """How many equal sub-steps :func:`motion_valid` splits a motion into (at least 1).

    Robot ``r``'s spheres move at most ``sum_j |Δq_j| · lever[s, j]`` (lever: a bound on the distance
    from joint j's axis); each sub-step keeps that below ``fraction · step_radius`` for every sphere and
    below ``fraction`` of its smallest half extent for its held box. The other robots' ``step_ratio`` bounds
    their spheres' motion in step radii per step; the sub-steps keep that below ``fraction`` as well.
    """
    need = 0.0
    for s in range(world.n_sph[r]):
        d = 0.0
        for j in range(6):
            d += abs(q_b[j] - q_a[j]) * world.lever[r, s, j]
        need = max(need, d / world.step_radius[r, s])
    if world.held_on[r]:
        ext, small = _held_lever(world, r, world.held_pose[r], world.held_h[r])
        need = max(need, _held_disp(world, r, q_a, q_b, ext) / small)
    lo = min(t_a, t_b)
    hi = max(t_a, t_b)
    other = 0.0
    for o in range(world.n_robots):
        n = timeline.n_steps[o]
        if o == r or n < 2:
            continue
        for k in range(max(int(math.floor(lo)), 0), min(int(math.ceil(hi)), n - 1)):
            other = max(other, timeline.step_ratio[o, k])
    need = max(need, other * (hi - lo))
    return max(1, int(math.ceil(need / world.fraction)))


@njit(cache=True)
def motion_valid(
    world: World, r: int, q_a: Array, t_a: float, q_b: Array, t_b: float, timeline: Timeline
) -> bool:  # pragma: no cover - compiled
    """Whether the straight joint-space motion ``(q_a, t_a) → (q_b, t_b)`` of robot ``r`` is free.

    Checks the states at ``i / n`` for ``i = 1 … n`` (the start state is taken as checked already),
    ``n`` from :func:`motion_substeps`: between two checked states no sphere of any robot moves by
    more than ``world.fraction`` (default 0.5) of its step radius (its radius, at least 2 cm).
    """
    n = motion_substeps(world, r, q_a, t_a, q_b, t_b, timeline)
    m = min(n, MOTION_CHUNK)
    Q, present, hon, hT, hh, T = _inputs(world, m)
    out = np.zeros(m, dtype=np.bool_)
    q = np.empty(6)
    for c0 in range(0, n, m):  # in chunks: a blocked motion is most often blocked near its start
        c = min(m, n - c0)
        for i in range(c):
            s = (c0 + i + 1) / n
            for j in range(6):
                q[j] = q_a[j] + s * (q_b[j] - q_a[j])
            T[i] = t_a + s * (t_b - t_a)
            _fill_inputs(world, timeline, r, q, T[i], i, Q, present, hon, hT, hh)
        if _run(world, Q[:c], T[:c], present[:c], hon[:c], hT[:c], hh[:c], r, STATIC | PAIRS, True, out[:c]) >= 0:
            return False
    return True


@njit(cache=True)
def path_valid(world: World, r: int, path: Array, t0: float, timeline: Timeline) -> bool:  # pragma: no cover
    """Whether robot ``r`` following the grid path ``path`` ``(n, 6)`` from step ``t0`` is free: its first state,
    then each step's motion (:func:`motion_valid`); one call from Python for the whole path."""
    if not state_valid(world, r, path[0], t0, timeline):
        return False
    for i in range(path.shape[0] - 1):
        if not motion_valid(world, r, path[i], t0 + i, path[i + 1], t0 + i + 1, timeline):
            return False
    return True


@njit(cache=True)
def _fill_step(world: World, tl: Timeline, o: int, k: int) -> None:  # pragma: no cover - compiled
    """Bound of robot ``o`` at step ``k`` and its displacement bounds from step ``k`` to ``k + 1``."""
    sph = robot_spheres(world, o, tl.q[o, k])
    c = world.shoulder[o]
    rad = 0.0
    for s in range(sph.shape[0]):
        d = math.sqrt((sph[s, 0] - c[0]) ** 2 + (sph[s, 1] - c[1]) ** 2 + (sph[s, 2] - c[2]) ** 2) + sph[s, 3]
        rad = max(rad, d)
    if tl.held_on[o, k]:
        H = _mul(_mul(world_frames(world, o, tl.q[o, k])[7], world.ee_flange[o]), tl.held_pose[o, k])
        h = tl.held_h[o, k]
        d = math.sqrt((H[0, 3] - c[0]) ** 2 + (H[1, 3] - c[1]) ** 2 + (H[2, 3] - c[2]) ** 2)
        rad = max(rad, d + math.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2))
    tl.bound[o, k, 0] = c[0]
    tl.bound[o, k, 1] = c[1]
    tl.bound[o, k, 2] = c[2]
    tl.bound[o, k, 3] = rad
    tl.step_disp[o, k] = 0.0
    tl.step_ratio[o, k] = 0.0
    if k >= tl.n_steps[o] - 1:
        return
    qa = tl.q[o, k]
    qb = tl.q[o, k + 1]
    disp = 0.0
    ratio = 0.0
    for s in range(world.n_sph[o]):
        d = 0.0
        for j in range(6):
            d += abs(qb[j] - qa[j]) * world.lever[o, s, j]
        disp = max(disp, d)
        ratio = max(ratio, d / world.step_radius[o, s])
    for kk in (k, k + 1):
        if tl.held_on[o, kk]:
            ext, small = _held_lever(world, o, tl.held_pose[o, kk], tl.held_h[o, kk])
            d = _held_disp(world, o, qa, qb, ext)
            disp = max(disp, d)
            ratio = max(ratio, d / small)
            if kk == k + 1 and not tl.held_on[o, k]:
                disp += ext  # a box picked up between the steps appears near the flange
    tl.step_disp[o, k] = disp
    tl.step_ratio[o, k] = ratio


@njit(cache=True)
def fill_timeline(world: World, tl: Timeline, o: int, start: int = 0) -> None:  # pragma: no cover - compiled
    """Recompute robot ``o``'s per-step bounds from step ``start`` on after its ``q``/``held_*`` rows were written."""
    for k in range(max(start, 0), tl.n_steps[o]):
        _fill_step(world, tl, o, k)


def empty_timeline(world: World, capacity: int = 1) -> Timeline:
    """A timeline with no robot in it, room for ``capacity`` steps per robot."""
    R, T = world.n_robots, max(1, int(capacity))
    return Timeline(
        n_steps=np.zeros(R, dtype=np.int64),
        q=np.zeros((R, T, 6)),
        held_on=np.zeros((R, T), dtype=np.bool_),
        held_pose=np.tile(np.eye(4), (R, T, 1, 1)),
        held_h=np.zeros((R, T, 3)),
        bound=np.zeros((R, T, 4)),
        step_disp=np.zeros((R, T)),
        step_ratio=np.zeros((R, T)),
    )


def with_trajectory(
    world: World,
    timeline: Timeline,
    r: int,
    qs: Array,
    held_on: BoolArray | None = None,
    held_pose: Array | None = None,
    held_h: Array | None = None,
    keep: int = 0,
) -> Timeline:
    """``timeline`` with robot ``r``'s motion set to joints ``qs`` ``(n, 6)`` (and what it holds per step).

    Grows the capacity when needed (returning a new timeline); otherwise edits ``timeline`` in place
    and returns it. ``held_on`` is ``(n,)``; ``held_pose`` / ``held_h`` are per step ``(n, 4, 4)`` /
    ``(n, 3)`` or one value for all steps. ``qs`` of length 0 removes the robot. ``keep``: the first
    ``keep`` steps are known to be what the timeline holds already (a track extended), so only the bounds
    from the last of them on are recomputed.
    """
    q = np.ascontiguousarray(qs, dtype=np.float64).reshape(-1, 6)
    n = len(q)
    tl = timeline
    if n > tl.q.shape[1]:
        bigger = empty_timeline(world, max(n, 2 * tl.q.shape[1]))
        T = tl.q.shape[1]
        for name in Timeline._fields[1:]:
            getattr(bigger, name)[:, :T] = getattr(tl, name)
        bigger.n_steps[:] = tl.n_steps
        tl = bigger
    tl.q[r, :n] = q
    tl.held_on[r, :n] = False if held_on is None else np.asarray(held_on, dtype=np.bool_)
    if held_pose is not None:
        tl.held_pose[r, :n] = np.asarray(held_pose, dtype=np.float64)
    if held_h is not None:
        tl.held_h[r, :n] = np.asarray(held_h, dtype=np.float64)
    tl.n_steps[r] = n
    fill_timeline(world, tl, r, min(keep, n) - 1)
    return tl


def sphere_sphere(a: Array, b: Array) -> bool:
    """Whether spheres ``(x, y, z, r)`` overlap (the compiled test)."""
    A = np.asarray(a, dtype=np.float64).reshape(1, 1, 4)
    B = np.asarray(b, dtype=np.float64).reshape(1, 1, 4)
    return bool(_ss(A, 0, 0, B, 0, 0))


def sphere_box(s: Array, c: Array, R: Array, h: Array) -> bool:
    """Whether sphere ``s`` overlaps the box (centre ``c``, axes = columns of ``R``, half extents ``h``)."""
    f = np.float64
    S = np.asarray(s, dtype=f).reshape(1, 1, 4)
    return bool(
        _sb(
            S,
            0,
            0,
            np.asarray(c, dtype=f).reshape(1, 3),
            np.asarray(R, dtype=f).reshape(1, 3, 3),
            np.asarray(h, dtype=f).reshape(1, 3),
            0,
        )
    )


def box_box(cA: Array, RA: Array, hA: Array, cB: Array, RB: Array, hB: Array) -> bool:
    """Whether two oriented boxes overlap."""
    f = np.float64
    return bool(
        _bb(
            np.asarray(cA, dtype=f).reshape(1, 3),
            np.asarray(RA, dtype=f).reshape(1, 3, 3),
            np.asarray(hA, dtype=f).reshape(1, 3),
            0,
            np.asarray(cB, dtype=f).reshape(1, 3),
            np.asarray(RB, dtype=f).reshape(1, 3, 3),
            np.asarray(hB, dtype=f).reshape(1, 3),
            0,
        )
    )
