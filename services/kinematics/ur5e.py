"""UR5e forward and analytic inverse kinematics, exactly as the MuJoCo Menagerie ``ur5e.xml`` defines them.

Every pose here is in the robot's *mount frame*: the frame the whole Menagerie model is attached at in a
scene (its world pose is ``RobotConfig.base``). Joint order: shoulder_pan, shoulder_lift, elbow, wrist_1,
wrist_2, wrist_3. The *flange* is the model's ``attachment_site``.

The chain, read off ``ur5e.xml`` (``<body pos=… quat=…>`` then its hinge, which sits at the body origin):

====================  =====================  =================  ==========
frame                 pos in parent (m)      quat (w, x, y, z)  joint axis
====================  =====================  =================  ==========
base                  0 0 0                  0 0 0 -1  (Rz π)   —
shoulder_link         0 0 0.163              1 0 0 0            z
upper_arm_link        0 0.138 0              1 0 1 0 (Ry π/2)   y
forearm_link          0 -0.131 0.425         1 0 0 0            y
wrist_1_link          0 0 0.392              1 0 1 0 (Ry π/2)   y
wrist_2_link          0 0.127 0              1 0 0 0            z
wrist_3_link          0 0 0.1                1 0 0 0            y
attachment_site       0 0.1 0                -1 1 0 0 (Rx -π/2) —
====================  =====================  =================  ==========

So, in the base body's frame, ``R_flange = Rz(q1)·Ry(q2 + q3 + q4 + π)·Rz(q5)·Ry(q6)·Rx(-π/2)`` and the arm
has the classic UR geometry with the DH-like lengths ``d1 = 0.163`` (shoulder height), ``a2 = 0.425``
(upper arm), ``a3 = 0.392`` (forearm), ``d4 = 0.138 - 0.131 + 0.127 = 0.134`` (lateral offset of the
wrist from the shoulder-pan axis), ``d5 = 0.1`` (wrist 2) and ``d6 = 0.1`` (wrist 3 to flange). These
are the Menagerie's rounded values, not the UR5e datasheet's (d1 0.1625, a3 0.3922, d4 0.1333, …).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from retamp.errors import InvalidInputError
from services.kinematics.transforms import (
    as_pose_matrix,
    pose_to_matrix,
    rigid_inverse,
)

Array = NDArray[np.float64]

JOINT_NAMES: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
FRAME_NAMES: tuple[str, ...] = (
    "base",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
    "attachment_site",
)
"""The frames of :func:`link_frames`, in order: the seven Menagerie bodies, then the flange site."""
BODY_NAMES: tuple[str, ...] = FRAME_NAMES[:7]
FLANGE_SITE = "attachment_site"

_LOCAL_POS = np.array(
    [
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.163],
        [0.0, 0.138, 0.0],
        [0.0, -0.131, 0.425],
        [0.0, 0.0, 0.392],
        [0.0, 0.127, 0.0],
        [0.0, 0.0, 0.1],
        [0.0, 0.1, 0.0],
    ]
)
_LOCAL_QUAT = np.array(
    [
        [0.0, 0.0, 0.0, -1.0],
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [-1.0, 1.0, 0.0, 0.0],
    ]
)
LOCAL_FRAMES: Array = np.stack([pose_to_matrix(p, q) for p, q in zip(_LOCAL_POS, _LOCAL_QUAT, strict=True)])
"""``(8, 4, 4)``: each frame of :data:`FRAME_NAMES` in its parent (the mount for ``base``), joints at zero."""
JOINT_AXES = np.array([2, 1, 1, 1, 2, 1], dtype=np.int64)
"""Axis (0 x, 1 y, 2 z) of each hinge in its body's frame."""

_FULL_TURN_RANGE = (-6.28319, 6.28319)  # <default class="ur5e"><joint range=…>: just beyond ±2π
_ELBOW_RANGE = (-3.1415, 3.1415)  # <default class="size3_limited">: just inside ±π
JOINT_LIMITS: Array = np.array([_FULL_TURN_RANGE, _FULL_TURN_RANGE, _ELBOW_RANGE] + [_FULL_TURN_RANGE] * 3)
"""``(6, 2)`` lower/upper joint limits (rad), in joint order."""

D1 = float(_LOCAL_POS[1, 2])
"""Shoulder height: base to the shoulder-lift axis (shoulder_link z)."""
A2 = float(_LOCAL_POS[3, 2])
"""Upper-arm length: shoulder-lift to elbow axis (forearm_link z)."""
A3 = float(_LOCAL_POS[4, 2])
"""Forearm length: elbow to wrist-1 axis (wrist_1_link z)."""
D4 = float(_LOCAL_POS[2, 1] + _LOCAL_POS[3, 1] + _LOCAL_POS[5, 1])
"""Lateral offset of the wrist from the shoulder-pan axis, along the lift axes: 0.138 - 0.131 + 0.127."""
D5 = float(_LOCAL_POS[6, 2])
"""Wrist 2 to wrist 3 origin, along the wrist-2 axis (wrist_3_link z)."""
D6 = float(_LOCAL_POS[7, 1])
"""Wrist 3 origin to the flange, along the wrist-3 axis (attachment_site y)."""

_BASE_IN_MOUNT = LOCAL_FRAMES[0]
_BASE_IN_MOUNT_INV = rigid_inverse(_BASE_IN_MOUNT)
_FLANGE_IN_WRIST3_ROT = np.ascontiguousarray(LOCAL_FRAMES[7, :3, :3])
IK_TOLERANCE = 1e-9
"""A candidate IK solution is kept only when its FK is this close to the target (m and rad)."""
_CLAMP = 1e-9


@njit(cache=True)
def link_frames_into(q: Array, out: Array) -> None:  # pragma: no cover - compiled
    """Write the ``(8, 4, 4)`` mount-frame poses of :data:`FRAME_NAMES` at joint vector ``q`` into ``out``."""
    out[0] = LOCAL_FRAMES[0]  # the base body has no joint; its parent is the mount
    for i in range(1, 8):
        L = LOCAL_FRAMES[i]
        P = out[i - 1]
        N = out[i]
        for r in range(3):
            for c in range(4):
                N[r, c] = P[r, 0] * L[0, c] + P[r, 1] * L[1, c] + P[r, 2] * L[2, c]
            N[r, 3] += P[r, 3]
        N[3, 0] = 0.0
        N[3, 1] = 0.0
        N[3, 2] = 0.0
        N[3, 3] = 1.0
        if i <= 6:  # right-multiply by the hinge rotation about body axis k: mixes columns a and b
            k = JOINT_AXES[i - 1]
            a = (k + 1) % 3
            b = (k + 2) % 3
            cq = math.cos(q[i - 1])
            sq = math.sin(q[i - 1])
            for r in range(3):
                ca = N[r, a]
                cb = N[r, b]
                N[r, a] = cq * ca + sq * cb
                N[r, b] = -sq * ca + cq * cb


@njit(cache=True)
def link_frames_batch(qs: Array) -> Array:  # pragma: no cover - compiled
    """``(n, 8, 4, 4)`` mount-frame poses of :data:`FRAME_NAMES` per row of ``qs`` (float64 ``(n, 6)``)."""
    n = qs.shape[0]
    out = np.empty((n, 8, 4, 4))
    for j in range(n):
        link_frames_into(qs[j], out[j])
    return out


@njit(cache=True)
def fk_batch(qs: Array) -> Array:  # pragma: no cover - compiled
    """``(n, 4, 4)`` mount-frame flange poses per row of ``qs`` (float64 ``(n, 6)``)."""
    n = qs.shape[0]
    out = np.empty((n, 4, 4))
    scratch = np.empty((8, 4, 4))
    for j in range(n):
        link_frames_into(qs[j], scratch)
        out[j] = scratch[7]
    return out


def _joints(q: ArrayLike) -> Array:
    v = np.ascontiguousarray(q, dtype=np.float64)
    if v.shape != (6,):
        raise InvalidInputError(f"joint vector must have shape (6,), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidInputError(f"joint vector must be finite, got {v.tolist()}")
    return v


def link_frames(q: ArrayLike) -> Array:
    """``(8, 4, 4)`` mount-frame poses of :data:`FRAME_NAMES` (MuJoCo's body frames, then the flange)."""
    return link_frames_batch(_joints(q)[None, :])[0]


def fk(q: ArrayLike) -> Array:
    """Mount-frame 4×4 pose of the flange (``attachment_site``) at joint vector ``q``."""
    return fk_batch(_joints(q)[None, :])[0]


def within_limits(q: ArrayLike, tol: float = 0.0) -> bool:
    """Whether every joint of ``q`` lies within :data:`JOINT_LIMITS` (widened by ``tol``)."""
    v = np.asarray(q, dtype=np.float64)
    return bool(np.all(v >= JOINT_LIMITS[:, 0] - tol) and np.all(v <= JOINT_LIMITS[:, 1] + tol))


_SINGULAR = 1e-12
"""|sin q5| below this is the wrist singularity."""
_OUT = 2.0
"""What :func:`_clamped` returns for a value out of [-1, 1] by more than rounding."""


@njit(cache=True)
def _clamped(x: float) -> float:  # pragma: no cover - compiled
    """``x`` clamped into [-1, 1] when it is out only by rounding, else :data:`_OUT`."""
    if abs(x) <= 1.0:
        return x
    return math.copysign(1.0, x) if abs(x) <= 1.0 + _CLAMP else _OUT


@njit(cache=True)
def _planar(
    q1: float, q5: float, q6: float, theta: float, wx: float, wz: float, out: Array, n: int
) -> int:  # pragma: no cover - compiled
    """Append both elbow branches for the lift joints to ``out`` from row ``n``; return the new count.

    ``(wx, wz)``: the wrist-3 origin in the shoulder-pan frame; ``θ = q2 + q3 + q4 + π`` is the summed lift
    angle; arm-plane angles are measured from z towards x.
    """
    u = wx - D5 * math.sin(theta)  # wrist-1 origin, relative to the shoulder-lift axis
    v = wz - D5 * math.cos(theta) - D1
    c3 = _clamped((u * u + v * v - A2 * A2 - A3 * A3) / (2.0 * A2 * A3))
    if c3 == _OUT:
        return n
    for elbow in (1.0, -1.0):
        q3 = elbow * math.acos(c3)
        q2 = math.atan2(u, v) - math.atan2(A3 * math.sin(q3), A2 + A3 * math.cos(q3)) - math.pi / 2
        out[n, 0] = q1
        out[n, 1] = q2
        out[n, 2] = q3
        out[n, 3] = theta - math.pi - q2 - q3
        out[n, 4] = q5
        out[n, 5] = q6
        n += 1
    return n


@njit(cache=True)
def _singular_theta(wx: float, wz: float) -> float:  # pragma: no cover - compiled
    """A summed lift angle that puts the wrist-1 origin at the mid-reach radius √(a2² + a3²), if it can."""
    cx, cz = wx, wz - D1
    rho = math.hypot(cx, cz)
    if rho < 1e-12:
        return 0.0
    cos_rel = (rho * rho + D5 * D5 - A2 * A2 - A3 * A3) / (2.0 * D5 * rho)
    return math.atan2(cx, cz) + math.acos(max(-1.0, min(1.0, cos_rel)))


@njit(cache=True)
def _candidates(T_base: Array, out: Array) -> int:  # pragma: no cover - compiled
    """All analytic branches (shoulder × wrist × elbow) for a flange pose in the base body's frame, written
    to the rows of ``out`` (8, 6); returns how many."""
    p5 = np.empty(3)
    for i in range(3):
        p5[i] = T_base[i, 3] - D6 * T_base[i, 2]  # wrist-3 origin: the flange z axis is the wrist-3 axis
    r = math.hypot(p5[0], p5[1])
    if r < 1e-12:
        return 0
    ratio = _clamped(D4 / r)  # the wrist-3 origin lies D4 off the pan axis, along the lift axes
    if ratio == _OUT:
        return 0
    phi = math.atan2(p5[1], p5[0])
    delta = math.asin(ratio)
    RF = np.zeros((3, 3))  # R·R_flangeᵀ
    for i in range(3):
        for c in range(3):
            for m in range(3):
                RF[i, c] += T_base[i, m] * _FLANGE_IN_WRIST3_ROT[c, m]
    n = 0
    for q1 in (phi - delta, phi - math.pi + delta):
        c1, s1 = math.cos(q1), math.sin(q1)
        wx = c1 * p5[0] + s1 * p5[1]  # wrist-3 origin in the shoulder-pan frame: (x, D4, z)
        wz = p5[2]
        A = np.empty((3, 3))  # Rz(q1)ᵀ·R·R_flangeᵀ = Ry(θ)·Rz(q5)·Ry(q6)
        for c in range(3):
            A[0, c] = c1 * RF[0, c] + s1 * RF[1, c]
            A[1, c] = -s1 * RF[0, c] + c1 * RF[1, c]
            A[2, c] = RF[2, c]
        s5_abs = math.hypot(A[1, 0], A[1, 2])  # its middle row is (s5·c6, c5, s5·s6)
        for wrist in (1.0, -1.0):
            q5 = math.atan2(wrist * s5_abs, A[1, 1])
            c5, s5 = math.cos(q5), math.sin(q5)
            if s5_abs > _SINGULAR:
                q6 = math.atan2(wrist * A[1, 2], wrist * A[1, 0])
                c6, s6 = math.cos(q6), math.sin(q6)
                # B = A·Ry(q6)ᵀ·Rz(q5)ᵀ = Ry(θ); only its first row is needed
                b0 = A[0, 0] * c6 + A[0, 2] * s6  # (A·Ry(q6)ᵀ)[0, 0]
                b1 = A[0, 1]  # (A·Ry(q6)ᵀ)[0, 1]
                B00 = b0 * c5 - b1 * s5
                B02 = A[0, 2] * c6 - A[0, 0] * s6
                n = _planar(q1, q5, q6, math.atan2(B02, B00), wx, wz, out, n)
                continue
            # wrist singularity: wrist-1 and wrist-3 axes are parallel, only θ ± q6 is fixed. Take q6 = 0,
            # or, when that leaves the wrist out of reach, the θ that centres it in the reachable annulus.
            B00 = A[0, 0] * c5 - A[0, 1] * s5  # (A·Rz(q5)ᵀ)[0, 0]
            B02 = A[0, 2]
            theta0 = math.atan2(B02, B00)
            m = _planar(q1, q5, 0.0, theta0, wx, wz, out, n)
            if m == n:
                theta = _singular_theta(wx, wz)
                q6 = math.copysign(1.0, A[1, 1]) * (theta0 - theta)
                m = _planar(q1, q5, q6, theta, wx, wz, out, n)
            n = m
    return n


@njit(cache=True)
def _wrap(a: float) -> float:  # pragma: no cover - compiled
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _rotation_error(A: Array, B: Array) -> float:  # pragma: no cover - compiled
    """Angle (rad) of ``Aᵀ·B`` for the rotation blocks of two poses (atan2 of the skew and trace parts)."""
    M = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for m in range(3):
                M[i, j] += A[m, i] * B[m, j]
    sx, sy, sz = M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]
    return math.atan2(0.5 * math.sqrt(sx * sx + sy * sy + sz * sz), 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0))


@njit(cache=True)
def _ik_solutions(T: Array, T_base: Array) -> Array:  # pragma: no cover - compiled
    """The checked, wrapped, distinct IK solutions ``(k, 6)`` for mount-frame flange pose ``T``
    (``T_base``: the same pose in the base body's frame)."""
    cands = np.empty((8, 6))
    n = _candidates(T_base, cands)
    kept = np.empty((8, 6))
    k = 0
    frames = np.empty((8, 4, 4))
    for i in range(n):
        c = cands[i]
        ok = True
        for j in range(6):
            c[j] = _wrap(c[j])
            if c[j] < JOINT_LIMITS[j, 0] or c[j] > JOINT_LIMITS[j, 1]:
                ok = False
        if not ok:
            continue
        link_frames_into(c, frames)
        P = frames[7]
        dx, dy, dz = P[0, 3] - T[0, 3], P[1, 3] - T[1, 3], P[2, 3] - T[2, 3]
        if math.sqrt(dx * dx + dy * dy + dz * dz) > IK_TOLERANCE:
            continue
        if _rotation_error(P, T) > IK_TOLERANCE:
            continue
        duplicate = False
        for m in range(k):
            far = 0.0
            for j in range(6):
                far = max(far, abs(_wrap(c[j] - kept[m, j])))
            if far < 1e-9:
                duplicate = True
                break
        if duplicate:
            continue
        kept[k] = c
        k += 1
    return kept[:k].copy()


def ik(T_mount_flange: ArrayLike) -> Array:
    """All distinct analytic IK solutions ``(k, 6)``, k ≤ 8, for a mount-frame flange pose.

    Each joint is wrapped into ``[-π, π)`` (inside the ±2π limits); branches whose elbow falls outside its
    ±3.1415 limit are dropped, as is any candidate whose FK misses the target by more than
    :data:`IK_TOLERANCE`. An unreachable target gives a ``(0, 6)`` array, never NaN. At the wrist singularity
    (wrist-2 angle 0 or π) wrist 1 and wrist 3 turn about parallel axes and only their combination is fixed:
    one representative per shoulder and elbow branch is returned (q6 = 0 when the arm reaches that way).
    Use :func:`wrapped_variants` for the ±2π equivalents.
    """
    return ik_solutions(as_pose_matrix(T_mount_flange, "flange target"))


def ik_solutions(T_mount_flange: Array) -> Array:
    """:func:`ik` of a pose already known to be a finite float 4×4 array (not checked again)."""
    return _ik_solutions(T_mount_flange, _BASE_IN_MOUNT_INV @ T_mount_flange)


def wrapped_variants(solutions: ArrayLike) -> Array:
    """Every ``q + 2πn`` (per joint) inside :data:`JOINT_LIMITS`, for each row of ``solutions`` ``(k, 6)``."""
    sols = np.asarray(solutions, dtype=np.float64).reshape(-1, 6)
    out: list[Array] = []
    two_pi = 2.0 * math.pi
    for q in sols:
        choices = []
        for j in range(6):
            lo, hi = JOINT_LIMITS[j]
            n_lo, n_hi = math.ceil((lo - q[j]) / two_pi), math.floor((hi - q[j]) / two_pi)
            choices.append([q[j] + two_pi * n for n in range(n_lo, n_hi + 1)])
        out.extend(np.array(combo) for combo in itertools.product(*choices))
    return np.stack(out) if out else np.zeros((0, 6))


@njit(cache=True)
def _nearest_wrapped(sols: Array, ref: Array) -> Array:  # pragma: no cover - compiled
    """:func:`nearest` with ``wrap``: per solution and joint the ``q + 2πn`` inside the limits closest to
    ``ref`` (that choice minimises both the largest move and the norm), then the cheapest solution."""
    two_pi = 2.0 * math.pi
    best = np.empty(6)
    best_cost = math.inf
    cand = np.empty(6)
    for i in range(sols.shape[0]):
        for j in range(6):
            lo, hi = JOINT_LIMITS[j, 0], JOINT_LIMITS[j, 1]
            n_lo = math.ceil((lo - sols[i, j]) / two_pi)
            n_hi = math.floor((hi - sols[i, j]) / two_pi)
            pick = math.nan
            for n in range(n_lo, n_hi + 1):
                v = sols[i, j] + two_pi * n
                if math.isnan(pick) or abs(v - ref[j]) < abs(pick - ref[j]):
                    pick = v
            cand[j] = pick
        worst = 0.0
        sq = 0.0
        for j in range(6):
            d = abs(cand[j] - ref[j])
            worst = max(worst, d)
            sq += d * d
        cost = worst + 1e-9 * math.sqrt(sq)
        if cost < best_cost:
            best_cost = cost
            best[:] = cand
    return best


def nearest(solutions: ArrayLike, q_ref: ArrayLike, *, wrap: bool = True) -> Array | None:
    """The solution closest to ``q_ref`` by the largest single-joint move; None when there is none.

    With ``wrap`` the ±2π equivalents inside the limits compete too, so a joint may take the shorter way
    round. The largest joint move is what sets the duration under a per-step joint-speed limit.
    """
    ref = _joints(q_ref)
    sols = np.ascontiguousarray(solutions, dtype=np.float64).reshape(-1, 6)
    if len(sols) == 0:
        return None
    if wrap:
        return np.asarray(_nearest_wrapped(sols, ref), dtype=np.float64)
    cost = np.max(np.abs(sols - ref), axis=1) + 1e-9 * np.linalg.norm(sols - ref, axis=1)
    return np.asarray(sols[int(np.argmin(cost))], dtype=np.float64)
