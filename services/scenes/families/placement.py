"""Placing boxes on supports: surfaces, footprints, resting poses and rejection sampling.

Footprints are bounding circles (radius = half the box's horizontal diagonal): conservative, cheap,
and independent of yaw, which suits rejection sampling. Containment on a surface is exact (the yawed
footprint rectangle must lie on the surface's top face).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from schemas import Bounds, Obstacle, Pose
from services.kinematics.transforms import yaw_of_quat
from services.scenes.families.base import FamilyConfig, PlacementError
from services.scenes.feasibility import MAX_GRASP_WIDTH

XY = tuple[float, float]
Size = tuple[float, float, float]

POSITION_DIGITS = 4
"""Sampled horizontal positions are rounded to 0.1 mm, sizes to 1 mm: readable JSON, exact resting z."""


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` about the world z axis."""
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


def draw_yaw(rng: np.random.Generator) -> float:
    return float(rng.uniform(-math.pi, math.pi))


def draw_box_size(rng: np.random.Generator, lo: float, hi: float, narrow: float | None = None) -> Size:
    """Box extents, each uniform in ``[lo, hi]``; with ``narrow`` one horizontal side (x or y, drawn)
    is at most ``narrow``, so a two-finger gripper can close across it."""
    sx, sy, sz = (round(float(v), 3) for v in rng.uniform(lo, hi, size=3))
    if narrow is not None and min(sx, sy) > narrow:
        side = round(float(rng.uniform(lo, min(hi, narrow))), 3)
        sx, sy = (side, sy) if rng.random() < 0.5 else (sx, side)
    return (sx, sy, sz)


def draw_size(rng: np.random.Generator, config: FamilyConfig) -> Size:
    """A box size for ``config``: with a gripper, one horizontal side fits the stroke with 5 mm to spare."""
    narrow = MAX_GRASP_WIDTH - 0.005 if config.end_effector == "gripper" else None
    return draw_box_size(rng, *config.box_size, narrow=narrow)


def footprint_radius(size: Size) -> float:
    return 0.5 * math.hypot(size[0], size[1])


def half_extents_along(size: Size, yaw: float) -> XY:
    """Half extents, along the x and y axes, of a box footprint turned by ``yaw``."""
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    return (c * hx + s * hy, s * hx + c * hy)


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle boxes may rest on: a support obstacle's top face, or a patch of floor."""

    support: str
    """Obstacle name, or ``"floor"``."""
    top: float
    center: XY
    half: XY
    yaw: float = 0.0

    @classmethod
    def of(cls, obstacle: Obstacle) -> Surface:
        """The top face of an upright (yaw-only) support obstacle."""
        (x, y, z), (sx, sy, sz) = obstacle.pose.pos, obstacle.size
        return cls(obstacle.name, z + 0.5 * sz, (x, y), (0.5 * sx, 0.5 * sy), yaw_of_quat(obstacle.pose.quat))

    @classmethod
    def floor(cls, lo: XY, hi: XY) -> Surface:
        return cls(
            "floor", 0.0, (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])), (0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]))
        )

    @property
    def area(self) -> float:
        return 4.0 * self.half[0] * self.half[1]

    def _local(self, xy: XY) -> XY:
        dx, dy = xy[0] - self.center[0], xy[1] - self.center[1]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (c * dx + s * dy, -s * dx + c * dy)

    def holds(self, xy: XY, size: Size, yaw: float, margin: float = 0.0) -> bool:
        """Whether a box footprint centred at ``xy`` with ``yaw`` lies on this surface, ``margin`` inside."""
        lx, ly = self._local(xy)
        ex, ey = half_extents_along(size, yaw - self.yaw)
        return abs(lx) + ex <= self.half[0] - margin and abs(ly) + ey <= self.half[1] - margin

    def draw_center(self, rng: np.random.Generator) -> XY:
        lx, ly = rng.uniform(-self.half[0], self.half[0]), rng.uniform(-self.half[1], self.half[1])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x = self.center[0] + c * lx - s * ly
        y = self.center[1] + s * lx + c * ly
        return (round(float(x), POSITION_DIGITS), round(float(y), POSITION_DIGITS))


def resting_pose(xy: XY, yaw: float, surface: Surface, size: Size) -> Pose:
    """The pose of an upright box whose bottom face lies exactly on ``surface``."""
    return Pose(pos=(xy[0], xy[1], surface.top + 0.5 * size[2]), quat=yaw_quat(yaw))


def horizontal_distance(a: XY, b: XY) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def within_reach(xy: XY, bases: Sequence[XY], lo: float, hi: float) -> bool:
    """Whether some base lies at a horizontal distance in ``[lo, hi]`` from ``xy``."""
    return any(lo <= horizontal_distance(xy, b) <= hi for b in bases)


def reaching_bases(xy: XY, bases: Sequence[XY], lo: float, hi: float) -> list[XY]:
    """The bases that have ``xy`` within their reach window: a goal placed within reach of one of them can
    be reached by a robot that also reaches the start (a pick needs no handover)."""
    return [b for b in bases if within_reach(xy, [b], lo, hi)]


def inside(bounds: Bounds, xy: XY, size: Size, yaw: float, margin: float) -> bool:
    """Whether the yawed footprint lies inside the workspace's horizontal extent, ``margin`` inside."""
    ex, ey = half_extents_along(size, yaw)
    return (
        bounds.lo[0] + margin <= xy[0] - ex
        and xy[0] + ex <= bounds.hi[0] - margin
        and bounds.lo[1] + margin <= xy[1] - ey
        and xy[1] + ey <= bounds.hi[1] - margin
    )


@dataclass
class Layout:
    """Footprints placed so far (bounding circles) and the rule that keeps them apart."""

    clearance: float
    circles: list[tuple[XY, float]] = field(default_factory=list)

    def free(self, xy: XY, radius: float, ignore: int | None = None) -> bool:
        return all(
            horizontal_distance(xy, c) >= radius + r + self.clearance
            for i, (c, r) in enumerate(self.circles)
            if i != ignore
        )

    def add(self, xy: XY, radius: float) -> int:
        self.circles.append((xy, radius))
        return len(self.circles) - 1


Accept = Callable[[XY, Surface], bool]


def place_box(
    rng: np.random.Generator,
    size: Size,
    surfaces: Sequence[Surface],
    layout: Layout,
    accept: Accept,
    tries: int,
    what: str,
    margin: float = 0.01,
) -> Pose:
    """A resting pose for a box of ``size`` on one of ``surfaces`` (drawn by area), free in ``layout``.

    ``accept(xy, surface)`` adds the family's own rules (reach, distance to the bases, travel).
    Raises :class:`PlacementError` naming ``what`` after ``tries`` rejections.
    """
    areas = np.array([s.area for s in surfaces])
    radius = footprint_radius(size)
    for _ in range(tries):
        surface = surfaces[int(rng.choice(len(surfaces), p=areas / areas.sum()))]
        yaw = draw_yaw(rng)
        xy = surface.draw_center(rng)
        if surface.holds(xy, size, yaw, margin) and layout.free(xy, radius) and accept(xy, surface):
            layout.add(xy, radius)
            return resting_pose(xy, yaw, surface, size)
    raise PlacementError(f"could not place {what} (size {size}) in {tries} tries")
