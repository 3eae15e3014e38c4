"""Tiny inline scenes for the collision tests."""

from __future__ import annotations

import math

from schemas import Bounds, ObjectConfig, Obstacle, Pose, RobotConfig, SceneConfig
from schemas.scene import EndEffector


def yaw(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def arm_and_box(end_effector: EndEffector = "vacuum", **overrides: object) -> SceneConfig:
    """One UR5e at the origin, a box obstacle in front of it, one object on the floor."""
    fields: dict[str, object] = {
        "family": "random",
        "robots": [RobotConfig(id="r0", end_effector=end_effector, base=Pose(pos=(0.0, 0.0, 0.0)))],
        "objects": [
            ObjectConfig(
                id="b0", size=(0.06, 0.08, 0.1), start=Pose(pos=(-0.4, 0.3, 0.05)), goal=Pose(pos=(0.0, 0.5, 0.05))
            )
        ],
        "obstacles": [Obstacle(name="table", size=(0.3, 0.4, 0.3), pose=Pose(pos=(0.55, 0.0, 0.15), quat=yaw(0.4)))],
        "workspace": Bounds(lo=(-1.0, -1.0, 0.0), hi=(1.0, 1.0, 1.5)),
    }
    fields.update(overrides)
    return SceneConfig(**fields)  # type: ignore[arg-type]


def facing_arms(end_effector: EndEffector = "vacuum", gap: float = 0.9) -> SceneConfig:
    """Two UR5e facing each other ``gap`` apart, the second on a pedestal it is mounted on."""
    return SceneConfig(
        family="random",
        robots=[
            RobotConfig(id="a", end_effector=end_effector, base=Pose(pos=(0.0, 0.0, 0.0))),
            RobotConfig(
                id="b", end_effector=end_effector, base=Pose(pos=(gap, 0.0, 0.2), quat=yaw(math.pi)), mount="ped"
            ),
        ],
        objects=[
            ObjectConfig(
                id="b0", size=(0.05, 0.05, 0.05), start=Pose(pos=(0.45, 0.4, 0.025)), goal=Pose(pos=(0.45, -0.4, 0.025))
            )
        ],
        obstacles=[Obstacle(name="ped", size=(0.3, 0.3, 0.2), pose=Pose(pos=(gap, 0.0, 0.1)))],
        workspace=Bounds(lo=(-1.0, -1.0, 0.0), hi=(2.0, 1.0, 1.5)),
    )


def four_arms(end_effector: EndEffector = "vacuum") -> SceneConfig:
    """Four UR5e around a central box obstacle (the stand-in for a family scene)."""
    robots = []
    for i, (x, y) in enumerate(((0.6, 0.6), (-0.6, 0.6), (-0.6, -0.6), (0.6, -0.6))):
        robots.append(
            RobotConfig(id=f"r{i}", end_effector=end_effector, base=Pose(pos=(x, y, 0.0), quat=yaw(math.atan2(-y, -x))))
        )
    return SceneConfig(
        family="conveyor",
        robots=robots,
        objects=[
            ObjectConfig(
                id="b0", size=(0.06, 0.06, 0.06), start=Pose(pos=(0.0, 0.0, 0.33)), goal=Pose(pos=(0.0, 0.9, 0.03))
            )
        ],
        obstacles=[Obstacle(name="centre", size=(0.4, 0.4, 0.3), pose=Pose(pos=(0.0, 0.0, 0.15)))],
        workspace=Bounds(lo=(-1.5, -1.5, 0.0), hi=(1.5, 1.5, 1.5)),
    )
