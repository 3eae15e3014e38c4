"""The scene configuration: robots, objects, fixed obstacles and the drop workspace.

A ``SceneConfig`` is the initial state of a planning problem. It is self-contained: the scene builder
turns it into a MuJoCo model without knowing which family produced it.
"""

from __future__ import annotations

import hashlib
import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from schemas.geometry import Bounds, BoxSize, Frozen, Joints6, Obstacle, Pose

SCHEMA_VERSION = 1
"""Version of the SceneConfig layout; a file of another version is refused."""
MAX_ROBOTS = 6
MAX_OBJECTS = 8

Family = Literal["random", "husky", "conveyor", "shelf"]
FAMILIES: tuple[str, ...] = ("random", "husky", "conveyor", "shelf")
EndEffector = Literal["vacuum", "gripper"]
END_EFFECTORS: tuple[str, ...] = ("vacuum", "gripper")
RobotModel = Literal["ur5e"]

UR5E_HOME: tuple[float, float, float, float, float, float] = (
    -math.pi / 2,
    -math.pi / 2,
    math.pi / 2,
    -math.pi / 2,
    -math.pi / 2,
    0.0,
)
DEFAULT_VMAX = 0.05
"""Largest joint move per time step (rad), as in the TAPAS dataset."""


class RobotConfig(Frozen):
    """One UR5e arm: where its base stands, its tool, and its joint state."""

    id: str = Field(min_length=1, max_length=32, pattern=r"^[A-Za-z0-9_.-]+$")
    model: RobotModel = "ur5e"
    end_effector: EndEffector = "vacuum"
    base: Pose
    home: Joints6 = UR5E_HOME
    start: Joints6 | None = Field(default=None, description="joint angles at the start; home when absent")
    vmax: Joints6 = (DEFAULT_VMAX,) * 6
    mount: str | None = Field(default=None, description="name of the obstacle the base is fixed to")

    @field_validator("vmax")
    @classmethod
    def _positive_vmax(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        for i, x in enumerate(v):
            if not 0.0 < x <= 1.0:
                raise ValueError(f"vmax[{i}] is {x}; allowed range is (0, 1] rad per step")
        return v

    @property
    def start_q(self) -> tuple[float, float, float, float, float, float]:
        return self.start if self.start is not None else self.home


class ObjectConfig(Frozen):
    """A movable box: its size, start and goal pose; optionally held by a robot at the start."""

    id: str = Field(min_length=1, max_length=32, pattern=r"^[A-Za-z0-9_.-]+$")
    size: BoxSize
    start: Pose
    goal: Pose
    held_by: str | None = Field(default=None, description="id of the robot holding it at the start")
    grasp: Pose | None = Field(default=None, description="pose relative to the holder's end-effector frame")

    @model_validator(mode="after")
    def _grasp_with_holder(self) -> ObjectConfig:
        if (self.held_by is None) != (self.grasp is None):
            raise ValueError("held_by and grasp go together: give both (a held object) or neither")
        return self


class SceneConfig(Frozen):
    """An initial configuration of the robot-object system."""

    schema_version: Literal[1] = 1
    family: Family
    seed: int | None = Field(default=None, ge=0, lt=2**63)
    robots: list[RobotConfig] = Field(min_length=1, max_length=MAX_ROBOTS)
    objects: list[ObjectConfig] = Field(min_length=1, max_length=MAX_OBJECTS)
    obstacles: list[Obstacle] = Field(default_factory=list, max_length=64)
    workspace: Bounds = Field(description="invisible walls that keep dropped objects within reach")
    time_step_s: float = Field(default=0.05, gt=0.0, le=1.0, description="duration of one step (s)")
    floor: bool = Field(default=True, description="a ground plane at z = 0")

    @model_validator(mode="after")
    def _references(self) -> SceneConfig:
        _unique("robots", [r.id for r in self.robots])
        _unique("objects", [o.id for o in self.objects])
        _unique("obstacles", [o.name for o in self.obstacles])
        robot_ids = {r.id for r in self.robots}
        obstacle_names = {o.name for o in self.obstacles}
        for r in self.robots:
            if r.mount is not None and r.mount not in obstacle_names:
                raise ValueError(
                    f"robot {r.id!r}: mount {r.mount!r} is not an obstacle; known: {sorted(obstacle_names)}"
                )
        holders: dict[str, str] = {}
        for o in self.objects:
            if o.held_by is None:
                continue
            if o.held_by not in robot_ids:
                raise ValueError(f"object {o.id!r}: held_by {o.held_by!r} is not a robot; known: {sorted(robot_ids)}")
            if o.held_by in holders:
                raise ValueError(f"robot {o.held_by!r} holds both {holders[o.held_by]!r} and {o.id!r}; one at most")
            holders[o.held_by] = o.id
        return self

    def robot(self, robot_id: str) -> RobotConfig:
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise KeyError(robot_id)

    def object(self, object_id: str) -> ObjectConfig:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(object_id)

    def content_hash(self) -> str:
        """A stable id of the configuration's content (the seed that produced it excluded)."""
        body = self.model_dump_json(exclude={"seed"})
        return hashlib.sha256(body.encode()).hexdigest()


def _unique(what: str, ids: list[str]) -> None:
    seen: set[str] = set()
    for i in ids:
        if i in seen:
            raise ValueError(f"duplicate id {i!r} in {what}; ids must be unique")
        seen.add(i)
