"""Pydantic models: the single source of truth for every record retamp reads or writes."""

from schemas.geometry import Bounds, Obstacle, Pose
from schemas.scene import (
    END_EFFECTORS,
    FAMILIES,
    MAX_OBJECTS,
    MAX_ROBOTS,
    ObjectConfig,
    RobotConfig,
    SceneConfig,
)
from schemas.task import Sequence, Task

__all__ = [
    "END_EFFECTORS",
    "FAMILIES",
    "MAX_OBJECTS",
    "MAX_ROBOTS",
    "Bounds",
    "ObjectConfig",
    "Obstacle",
    "Pose",
    "RobotConfig",
    "SceneConfig",
    "Sequence",
    "Task",
]
