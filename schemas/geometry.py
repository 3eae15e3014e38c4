"""Geometric value types shared by every schema: vectors, quaternions, poses, boxes, bounds."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

MIN_BOX_SIZE = 0.01
MAX_BOX_SIZE = 0.5
MAX_COORDINATE = 100.0
"""Positions are in metres; anything farther than this from the origin is refused as a unit error."""


def _finite(values: tuple[float, ...]) -> tuple[float, ...]:
    for i, v in enumerate(values):
        if not math.isfinite(v):
            raise ValueError(f"component {i} is {v}; every component must be a finite number")
    return values


def _bounded(values: tuple[float, ...]) -> tuple[float, ...]:
    for i, v in enumerate(values):
        if abs(v) > MAX_COORDINATE:
            raise ValueError(f"component {i} is {v}; allowed range is [-{MAX_COORDINATE}, {MAX_COORDINATE}] m")
    return values


def _quaternion(values: tuple[float, ...]) -> tuple[float, ...]:
    norm = math.sqrt(sum(v * v for v in values))
    if norm < 1e-9:
        raise ValueError("quaternion has zero length; give (w, x, y, z) with a non-zero norm")
    if abs(norm - 1.0) <= 1e-12:
        return values
    return tuple(v / norm for v in values)


Vec3 = Annotated[tuple[float, float, float], AfterValidator(_finite), AfterValidator(_bounded)]
"""A 3-vector in metres."""

Quat = Annotated[tuple[float, float, float, float], AfterValidator(_finite), AfterValidator(_quaternion)]
"""A unit quaternion (w, x, y, z); a non-unit one is normalised, a zero one refused."""

Joints6 = Annotated[tuple[float, float, float, float, float, float], AfterValidator(_finite)]
"""Six joint values (radians, or radians per step for velocity limits)."""


def _box_size(values: tuple[float, ...]) -> tuple[float, ...]:
    for i, v in enumerate(values):
        if not (MIN_BOX_SIZE <= v <= MAX_BOX_SIZE):
            raise ValueError(
                f"size component {i} is {v} m; allowed range is [{MIN_BOX_SIZE}, {MAX_BOX_SIZE}] m (full extents)"
            )
    return values


BoxSize = Annotated[tuple[float, float, float], AfterValidator(_finite), AfterValidator(_box_size)]
"""Full extents of a movable box, each in [0.01, 0.5] m."""


def _positive(values: tuple[float, ...]) -> tuple[float, ...]:
    for i, v in enumerate(values):
        if not (0.0 < v <= 2 * MAX_COORDINATE):
            raise ValueError(f"size component {i} is {v} m; it must be positive and at most {2 * MAX_COORDINATE}")
    return values


ObstacleSize = Annotated[tuple[float, float, float], AfterValidator(_finite), AfterValidator(_positive)]
"""Full extents of a fixed obstacle box."""

IDENTITY_QUAT: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


class Frozen(BaseModel):
    """Immutable, strict about unknown fields."""

    model_config = ConfigDict(frozen=True, extra="forbid")


class Pose(Frozen):
    """A rigid pose in the world frame: position (m) and orientation (w, x, y, z)."""

    pos: Vec3
    quat: Quat = IDENTITY_QUAT


class Bounds(Frozen):
    """An axis-aligned box in the world frame, given by its lower and upper corners."""

    lo: Vec3
    hi: Vec3

    @model_validator(mode="after")
    def _ordered(self) -> Bounds:
        for axis, (a, b) in enumerate(zip(self.lo, self.hi, strict=True)):
            if not a < b:
                raise ValueError(f"bounds axis {axis}: lo={a} must be below hi={b}")
        return self

    def contains(self, point: tuple[float, float, float], margin: float = 0.0) -> bool:
        return all(a - margin <= p <= b + margin for a, p, b in zip(self.lo, point, self.hi, strict=True))


class Obstacle(Frozen):
    """A fixed oriented box: a table top, a shelf board, the conveyor strip, the Husky chassis, a wall."""

    name: str = Field(min_length=1, max_length=64)
    kind: str = Field(default="box", min_length=1, max_length=32)
    size: ObstacleSize
    pose: Pose
    support: bool = Field(default=True, description="boxes may rest on its top face")
