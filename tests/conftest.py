"""Shared fixtures: tiny scenes that build in milliseconds."""

from __future__ import annotations

import pytest

from schemas import Bounds, ObjectConfig, Pose, RobotConfig, SceneConfig


def one_arm_scene(**overrides: object) -> SceneConfig:
    """One UR5e on the floor at the origin and one box in front of it."""
    fields: dict[str, object] = {
        "family": "random",
        "seed": 0,
        "robots": [RobotConfig(id="r0", base=Pose(pos=(0.0, 0.0, 0.0)))],
        "objects": [
            ObjectConfig(
                id="b0",
                size=(0.06, 0.06, 0.06),
                start=Pose(pos=(0.5, 0.0, 0.03)),
                goal=Pose(pos=(0.0, 0.5, 0.03)),
            )
        ],
        "workspace": Bounds(lo=(-1.0, -1.0, 0.0), hi=(1.0, 1.0, 1.5)),
    }
    fields.update(overrides)
    return SceneConfig(**fields)  # type: ignore[arg-type]


@pytest.fixture
def tiny_scene() -> SceneConfig:
    return one_arm_scene()
