"""Sphere covers contain their shapes: random points of each solid must lie in the union."""

from __future__ import annotations

import numpy as np
import pytest

from services.collision import cover


def _in_capsule(rng: np.random.Generator, r: float, h: float, n: int) -> np.ndarray:
    pts = rng.uniform([-r, -r, -h - r], [r, r, h + r], size=(4 * n, 3))
    axial = np.clip(pts[:, 2], -h, h)
    keep = (pts[:, 0] ** 2 + pts[:, 1] ** 2 + (pts[:, 2] - axial) ** 2) <= r * r
    return pts[keep][:n]


@pytest.mark.parametrize(("r", "h", "excess"), [(0.05, 0.2, 0.002), (0.06, 0.06, 0.002), (0.04, 0.02, 0.005)])
def test_capsule_and_cylinder_covers(r: float, h: float, excess: float) -> None:
    rng = np.random.default_rng(0)
    caps = cover.capsule_spheres(r, h, excess)
    assert np.all(caps[:, 3] <= r + excess + 1e-12)
    pts = _in_capsule(rng, r, h, 20000)
    assert cover.contains_points(caps, pts).all()
    # the worst points: on the rim circle halfway between two centres
    cyl = cover.cylinder_spheres(r, h, excess)
    assert np.all(cyl[:, 3] <= r + excess + 1e-12)
    pts = rng.uniform([-r, -r, -h], [r, r, h], size=(40000, 3))
    pts = pts[pts[:, 0] ** 2 + pts[:, 1] ** 2 <= r * r]
    rim = np.column_stack([r * np.cos(np.linspace(0, 6.3, 50)), r * np.sin(np.linspace(0, 6.3, 50))])
    corners = np.concatenate([np.column_stack([rim, np.full(50, z)]) for z in (-h, h)])
    assert cover.contains_points(cyl, np.concatenate([pts, corners])).all()


@pytest.mark.parametrize("half", [(0.011, 0.004, 0.009), (0.05, 0.04, 0.03), (0.2, 0.01, 0.1)])
def test_box_cover(half: tuple[float, float, float]) -> None:
    h = np.array(half)
    spheres = cover.box_spheres(h, 0.003)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-h, h, size=(8000, 3))
    corners = cover.box_piece(h)[0]
    assert cover.contains_points(spheres, np.concatenate([pts, corners])).all()
    assert np.all(spheres[:, 3] <= np.min(h) + 0.003 + 1e-12)


def _hull_points(rng: np.random.Generator, verts: np.ndarray, n: int) -> np.ndarray:
    """Random points of the convex hull: convex combinations, many near faces and vertices."""
    w = rng.exponential(size=(n, len(verts))) ** 4
    w /= w.sum(axis=1, keepdims=True)
    return w @ verts


def test_points_and_pieces_cover_the_hull() -> None:
    rng = np.random.default_rng(2)
    for _ in range(5):
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        verts = rng.normal(size=(30, 3)) * [0.05, 0.02, 0.01] @ R.T
        spheres = cover.points_spheres(verts, 0.004, slack=0.0)
        pts = np.concatenate([verts, _hull_points(rng, verts, 5000)])
        assert cover.contains_points(spheres, pts).all()
    # two boxes (an L shape) as pieces, moved
    a = cover.box_piece(np.array([0.05, 0.01, 0.01]))
    b = (cover.box_piece(np.array([0.01, 0.04, 0.01]))[0] + [0.04, 0.03, 0.0], cover.box_piece(np.zeros(3) + 1)[1])
    spheres = cover.pieces_spheres([a, b], 0.003)
    pts = np.concatenate([_hull_points(rng, a[0], 4000), _hull_points(rng, b[0], 4000), a[0], b[0]])
    assert cover.contains_points(spheres, pts).all()


def test_slab_points_are_the_cut_hull() -> None:
    verts, edges = cover.box_piece(np.array([1.0, 1.0, 1.0]))
    cut = cover._slab_points([(verts, edges)], np.array([1.0, 0.0, 0.0]), -0.5, 0.25)
    assert cut[:, 0].min() == pytest.approx(-0.5) and cut[:, 0].max() == pytest.approx(0.25)
    assert len(np.unique(cut.round(9), axis=0)) == 8


def test_enclosing_ball_contains_all() -> None:
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(5000, 3))
    ball = cover.enclosing_ball(pts)
    assert cover.contains_points(ball[None], pts).all()
    assert ball[3] < 1.2 * np.linalg.norm(pts, axis=1).max()


def test_tight_pieces_cover_and_support_excess() -> None:
    rng = np.random.default_rng(4)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    box, edges = cover.box_piece(np.array([0.04, 0.03, 0.008]))
    verts = box @ R.T
    piece = (verts, edges)
    tight = cover.pieces_spheres([piece], 0.003, tight=True)
    loose = cover.pieces_spheres([piece], 0.003)
    assert cover.contains_points(tight, np.concatenate([verts, _hull_points(rng, verts, 5000)])).all()
    assert cover.support_excess(tight, verts) <= cover.support_excess(loose, verts) + 1e-12
    assert cover.support_excess(tight, verts) >= 0.0  # a cover reaches at least as far as the hull
    one = np.array([[0.0, 0.0, 0.0, 1.0]])  # a unit ball about points on its surface: no excess
    assert cover.support_excess(one, cover.directions(500)) == pytest.approx(0.0, abs=1e-2)


def test_directions_are_unit_and_spread() -> None:
    d = cover.directions(1000)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.abs(d.mean(axis=0)).max() < 0.01


def test_containing_cylinder_holds_every_point() -> None:
    rng = np.random.default_rng(5)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    # points of a cylinder (radius 0.03, half height 0.01) turned by R and moved
    a = rng.uniform(0, 2 * np.pi, 3000)
    rho = 0.03 * np.sqrt(rng.uniform(0, 1, 3000))
    pts = np.column_stack([rho * np.cos(a), rho * np.sin(a), rng.uniform(-0.01, 0.01, 3000)]) @ R.T + [0.1, 0, 0.2]
    ends, radius = cover.containing_cylinder(pts)
    axis = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
    t = (pts - ends[0]) @ axis
    radial = np.linalg.norm(pts - ends[0] - np.outer(t, axis), axis=1)
    assert np.all(radial <= radius) and np.all(t >= -1e-9) and np.all(t <= np.linalg.norm(ends[1] - ends[0]) + 1e-9)
    assert radius < 0.031 and np.linalg.norm(ends[1] - ends[0]) < 0.021  # about the cylinder's own axis
