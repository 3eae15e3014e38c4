"""Provably conservative sphere coverings of collision shapes (pure geometry, no MuJoCo).

Every function returns spheres ``(k, 4)`` (centre xyz, radius) in the shape's frame whose union contains
the whole solid shape, not only its surface or vertices. No safety margin is added here.

- capsule / cylinder (axis z, MuJoCo's convention): centres on the axis with spacing ``s``. A point at
  radial distance ``≤ r`` and axial distance ``≤ s/2`` from a centre lies in a sphere of radius
  ``sqrt(r² + (s/2)²)``; the capsule caps are inside the end spheres (``R ≥ r``); for a cylinder the
  centres sit ``s/2`` inside the end discs, so the rims are covered too.
- box (half extents ``a ≥ b ≥ c``): centres on the mid-plane of the thinnest axis, on the cell centres
  of an ``n_a × n_b`` grid; any point is within ``(s_a/2, s_b/2, c)`` of a centre, hence inside radius
  ``sqrt(c² + (s_a/2)² + (s_b/2)²)``.
- point sets (a mesh's convex hull, the same link at several joint positions): an oriented bounding box
  of the points contains their convex hull (a box is convex), then the box cover.

``excess`` bounds how far a sphere may stick out beyond the flat or round face it covers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _axis_step(radius: float, excess: float) -> float:
    """Largest centre spacing ``s`` with ``sqrt(r² + (s/2)²) ≤ r + excess``."""
    return 2.0 * math.sqrt((radius + excess) ** 2 - radius**2)


def capsule_spheres(radius: float, half_length: float, excess: float) -> Array:
    """Spheres covering a capsule (axis z, centred), each at most ``excess`` wider than the capsule."""
    n = max(1, math.ceil(2.0 * half_length / _axis_step(radius, excess)))
    s = 2.0 * half_length / n
    out = np.zeros((n + 1, 4))
    out[:, 2] = np.linspace(-half_length, half_length, n + 1)
    out[:, 3] = math.sqrt(radius**2 + (s / 2.0) ** 2)
    return out


def cylinder_spheres(radius: float, half_height: float, excess: float) -> Array:
    """Spheres covering a solid cylinder (axis z, centred), rims included."""
    n = max(1, math.ceil(2.0 * half_height / _axis_step(radius, excess)))
    s = 2.0 * half_height / n
    out = np.zeros((n, 4))
    out[:, 2] = -half_height + s * (np.arange(n) + 0.5)
    out[:, 3] = math.sqrt(radius**2 + (s / 2.0) ** 2)
    return out


def prism_piece(radius: float, half_height: float, sides: int = 24) -> Piece:
    """A prism around a cylinder (axis z): its ``sides``-gon circumscribes the circle."""
    a = 2.0 * np.pi * np.arange(sides) / sides
    rho = radius / math.cos(math.pi / sides)
    ring = np.column_stack([rho * np.cos(a), rho * np.sin(a)])
    verts = np.concatenate(
        [np.column_stack([ring, np.full(sides, -half_height)]), np.column_stack([ring, np.full(sides, half_height)])]
    )
    k = np.arange(sides)
    edges = np.concatenate(
        [
            np.column_stack([k, (k + 1) % sides]),
            np.column_stack([k, (k + 1) % sides]) + sides,
            np.column_stack([k, k + sides]),
        ]
    )
    return verts, edges.astype(np.int64)


def cylinder_cover(radius: float, half_height: float, excess: float, max_spheres: int = 16) -> Array:
    """The tightest (least union volume) of several covers of a solid cylinder (axis z).

    Spheres on the axis bulge past the flat ends by ``R - s/2``, which is large for short, fat
    cylinders; covers of a circumscribed prism (grids on its mid-plane, balls per slab) do better there.
    """
    candidates = []
    e = excess
    while e < radius:
        candidates.append(cylinder_spheres(radius, half_height, e))
        e *= 2.0
    candidates.append(pieces_spheres([prism_piece(radius, half_height)], excess, max_spheres=max_spheres))
    fitting = [c for c in candidates if len(c) <= max_spheres] or [min(candidates, key=len)]
    return min(fitting, key=union_volume)


def box_spheres(half: Array, excess: float) -> Array:
    """Spheres covering a centred axis-aligned box with half extents ``half``."""
    h = np.asarray(half, dtype=np.float64)
    order = np.argsort(h)[::-1]  # a, b (the grid axes), c (the thickness)
    a, b, c = (float(h[i]) for i in order)
    budget = (c + excess) ** 2 - c**2  # (s_a/2)² + (s_b/2)² may use this much
    s_target = 2.0 * math.sqrt(budget / 2.0)
    n_a = max(1, math.ceil(2.0 * a / s_target))
    n_b = max(1, math.ceil(2.0 * b / s_target))
    s_a, s_b = 2.0 * a / n_a, 2.0 * b / n_b
    radius = math.sqrt(c**2 + (s_a / 2.0) ** 2 + (s_b / 2.0) ** 2)
    ga = -a + s_a * (np.arange(n_a) + 0.5)
    gb = -b + s_b * (np.arange(n_b) + 0.5)
    out = np.zeros((n_a * n_b, 4))
    A, B = np.meshgrid(ga, gb, indexing="ij")
    out[:, order[0]] = A.ravel()
    out[:, order[1]] = B.ravel()
    out[:, 3] = radius
    return out


def oriented_box(points: Array) -> tuple[Array, Array, Array]:
    """``(R, centre, half)``: a box (axes = columns of ``R``) that contains every point.

    The axes are the principal axes of the points; the box is their tight extent along those axes.
    """
    p = np.asarray(points, dtype=np.float64)
    mean = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - mean, full_matrices=False)
    R = vt.T if vt.shape == (3, 3) else np.eye(3)
    if np.linalg.det(R) < 0:
        R[:, 2] *= -1.0
    local = p @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    return R, R @ ((lo + hi) / 2.0), np.maximum((hi - lo) / 2.0, 1e-6)


def points_spheres(points: Array, excess: float, slack: float = 0.0) -> Array:
    """Spheres covering the convex hull of ``points``, grown by ``slack`` in every direction."""
    R, centre, half = oriented_box(points)
    local = box_spheres(half, excess)
    out = np.empty_like(local)
    out[:, :3] = local[:, :3] @ R.T + centre
    out[:, 3] = local[:, 3] + slack
    return out


Piece = tuple[Array, NDArray[np.int64]]
"""A convex polytope: its vertices ``(V, 3)`` and edges ``(E, 2)`` (vertex index pairs)."""


def _slab_points(pieces: list[Piece], axis: Array, lo: float, hi: float) -> Array:
    """Points whose convex hull, per piece, is that piece cut to ``lo <= axis·x <= hi``.

    The vertices of a convex polytope cut by two parallel planes are its own vertices between them and
    the points where its edges cross the planes.
    """
    out: list[Array] = []
    for verts, edges in pieces:
        u = verts @ axis
        out.append(verts[(u >= lo) & (u <= hi)])
        if len(edges) == 0:
            continue
        a, b = verts[edges[:, 0]], verts[edges[:, 1]]
        ua, ub = u[edges[:, 0]], u[edges[:, 1]]
        for plane in (lo, hi):
            cross = (ua - plane) * (ub - plane) < 0.0
            if cross.any():
                f = ((plane - ua[cross]) / (ub[cross] - ua[cross]))[:, None]
                out.append(a[cross] + f * (b[cross] - a[cross]))
    return np.concatenate(out) if out else np.zeros((0, 3))


def enclosing_ball(points: Array, iterations: int = 100, subsample: int = 1000) -> Array:
    """A small ball ``(x, y, z, r)`` containing every point.

    The centre comes from Bădoiu–Clarkson iterations on (a subsample of) the points; the radius is then
    the exact largest distance from that centre to any point, so the ball always contains them all.
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    sub = p if len(p) <= subsample else p[np.random.default_rng(0).choice(len(p), subsample, replace=False)]
    c = _ball_centre(np.ascontiguousarray(sub), (p.min(axis=0) + p.max(axis=0)) / 2.0, iterations)
    return np.array([*c, float(np.sqrt(((p - c) ** 2).sum(axis=1).max())) + 1e-9])


@njit(cache=True)
def _ball_centre(p: Array, c0: Array, iterations: int) -> Array:  # pragma: no cover - compiled
    c = c0.copy()
    for k in range(1, iterations + 1):
        best = -1.0
        far = 0
        for i in range(p.shape[0]):
            d = (p[i, 0] - c[0]) ** 2 + (p[i, 1] - c[1]) ** 2 + (p[i, 2] - c[2]) ** 2
            if d > best:
                best = d
                far = i
        for a in range(3):
            c[a] += (p[far, a] - c[a]) / (k + 1)
    return c


def union_volume(spheres: Array, samples: int = 20000, seed: int = 0) -> float:
    """Monte-Carlo volume of a union of spheres (a tightness score: every cover contains the shape)."""
    lo = (spheres[:, :3] - spheres[:, 3:]).min(axis=0)
    hi = (spheres[:, :3] + spheres[:, 3:]).max(axis=0)
    x = np.random.default_rng(seed).uniform(lo, hi, size=(samples, 3))  # same points for every candidate
    inside = np.zeros(samples, dtype=bool)
    for s in spheres:
        inside |= ((x - s[:3]) ** 2).sum(axis=1) <= s[3] ** 2
    return float(inside.mean() * np.prod(hi - lo))


def directions(n: int = 2000) -> Array:
    """``(n, 3)`` unit vectors spread evenly over the sphere (a Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0**0.5) * k
    rho = np.sqrt(1.0 - z * z)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


_DIRS = directions()


def support_excess(spheres: Array, points: Array) -> float:
    """Mean over directions of how far the union of ``spheres`` reaches beyond the hull of ``points``.

    In each direction ``d`` the excess is ``max(c·d + r) - max(p·d)``; its largest value over all ``d``
    is the farthest any point of the spheres lies from the hull (a tightness score of a cover).
    """
    reach = (spheres[:, :3] @ _DIRS.T + spheres[:, 3:4]).max(axis=0)
    return float((reach - (points @ _DIRS.T).max(axis=0)).mean())


def containing_cylinder(points: Array) -> tuple[Array, float]:
    """``(ends (2, 3), radius)`` of a solid cylinder that contains every point, reaching least beyond them.

    Tried about each principal axis of the points: the centre line through the smallest enclosing
    circle of the points projected across that axis, the ends at their extent along it.
    """
    p = np.asarray(points, dtype=np.float64)
    R, _, _ = oriented_box(p)
    best: tuple[float, Array, float] | None = None
    for k in range(3):
        a = R[:, k]
        u, v = R[:, (k + 1) % 3], R[:, (k + 2) % 3]
        flat = np.column_stack([p @ u, p @ v, np.zeros(len(p))])
        ball = enclosing_ball(flat)
        t = p @ a
        centre = ball[0] * u + ball[1] * v
        radius = float(np.sqrt(((flat[:, :2] - ball[:2]) ** 2).sum(axis=1).max())) + 1e-9
        ends = np.stack([centre + t.min() * a, centre + t.max() * a])
        mid, hh = ends.mean(axis=0), (t.max() - t.min()) / 2.0
        da = _DIRS @ a
        reach = _DIRS @ mid + radius * np.sqrt(np.clip(1.0 - da * da, 0.0, 1.0)) + hh * np.abs(da)
        score = float((reach - (p @ _DIRS.T).max(axis=0)).max())
        if best is None or score < best[0]:
            best = (score, ends, radius)
    assert best is not None
    return best[1], best[2]


def pieces_spheres(
    pieces: list[Piece],
    excess: float,
    slack: float = 0.0,
    max_slabs: int = 12,
    max_spheres: int = 24,
    tight: bool = False,
) -> Array:
    """Spheres covering the union of convex pieces, grown by ``slack``.

    Candidates: the principal box of the union cut into slabs along one of its axes, each slab covered
    either by one ball (its cut pieces' enclosing ball: capsule-like shapes) or by its own oriented
    box's cover (:func:`points_spheres`: flat shapes). The candidate with the smallest union volume
    (``tight``: the least :func:`support_excess`) wins among those with at most ``max_spheres``
    spheres (else the one with the fewest).
    """
    allpts = np.concatenate([v for v, _ in pieces])
    offsets = np.cumsum([0] + [len(v) for v, _ in pieces[:-1]])
    joined = [(allpts, np.concatenate([e + o for (_, e), o in zip(pieces, offsets, strict=True)]).astype(np.int64))]
    R, centre, half = oriented_box(allpts)
    candidates = [points_spheres(allpts, excess, slack)]
    for a in range(3):
        axis = R[:, a]
        c = float(centre @ axis)
        for n in range(1, max_slabs + 1):
            cuts = np.linspace(c - half[a], c + half[a], n + 1)
            parts = [_slab_points(joined, axis, float(cuts[k]), float(cuts[k + 1])) for k in range(n)]
            parts = [p for p in parts if len(p) >= 1]
            balls = np.stack([enclosing_ball(p) for p in parts])
            balls[:, 3] += slack
            candidates.append(balls)
            if 2 <= n <= 4:
                candidates.append(np.concatenate([points_spheres(p, excess, slack) for p in parts]))
    fitting = [c for c in candidates if len(c) <= max_spheres]
    if not fitting:
        return min(candidates, key=len)
    if tight:
        return min(fitting, key=lambda c: support_excess(c, allpts))
    return min(fitting, key=union_volume)


def faces_edges(faces: NDArray[np.int64]) -> NDArray[np.int64]:
    """Unique edges ``(E, 2)`` of triangles ``faces`` ``(F, 3)``."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0).astype(np.int64)


def box_piece(half: Array) -> Piece:
    """A centred box as a convex piece."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    verts = signs * np.asarray(half, dtype=np.float64)
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(signs[i] != signs[j]) == 1]
    return verts, np.array(edges, dtype=np.int64)


def transform_spheres(spheres: Array, T: Array) -> Array:
    """Spheres given in frame ``b`` expressed in frame ``a`` for the pose ``T = T_a_b``."""
    out = np.array(spheres, dtype=np.float64, copy=True)
    out[:, :3] = spheres[:, :3] @ T[:3, :3].T + T[:3, 3]
    return out


def contains_points(spheres: Array, points: Array) -> NDArray[np.bool_]:
    """Whether each point lies in the union of ``spheres`` (a test helper)."""
    d2 = ((points[:, None, :] - spheres[None, :, :3]) ** 2).sum(axis=2)
    return np.asarray((d2 <= spheres[None, :, 3] ** 2 + 1e-15).any(axis=1))
