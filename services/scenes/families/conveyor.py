"""``conveyor``: four UR5e around a central strip; 1–4 boxes move from the strip to the floor outside.

The strip (kind ``conveyor``, a long low box) runs along x through the origin. Two arms stand on each
side at ``(±arm_x, ±arm_y)``, home poses facing the strip. Goals lie on the floor beyond the arms
(``|y| >= goal_y[0]``), each within reach of some arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas import Bounds, ObjectConfig, Obstacle, Pose, RobotConfig, SceneConfig
from services.scenes.families.arms import base_pose, facing_yaw
from services.scenes.families.base import FamilyConfig, SceneFamily
from services.scenes.families.placement import (
    XY,
    Layout,
    Surface,
    draw_size,
    footprint_radius,
    horizontal_distance,
    place_box,
    reaching_bases,
    within_reach,
)

STRIP = "conveyor"


@dataclass(frozen=True)
class ConveyorConfig(FamilyConfig):
    robots: tuple[int, int] = (4, 4)
    objects: tuple[int, int] = (1, 4)
    strip_size: tuple[float, float, float] = (2.0, 0.3, 0.15)
    """Length (x), width (y), height of the strip (m)."""
    arm_x: float = 0.5
    arm_y: float = 0.6
    """Nearer than ~0.6 m, an arm's home-pose tool hovers over the strip and blocks the opposite arm."""
    goal_y: tuple[float, float] = (0.85, 1.25)
    """Goals lie on the floor with ``goal_y[0] <= |y| <= goal_y[1]``."""
    goal_x: float = 1.0
    """... and ``|x| <= goal_x``."""
    reach: tuple[float, float] = (0.3, 0.75)
    base_clearance: float = 0.22
    workspace_half: tuple[float, float] = (1.1, 1.3)
    """Half extents (x, y) of the drop workspace around the origin (m)."""


class ConveyorFamily(SceneFamily):
    name = "conveyor"
    robot_limits = (4, 4)
    object_limits = (1, 4)

    def default_config(self) -> ConveyorConfig:
        return ConveyorConfig()

    def sample(self, rng: np.random.Generator, config: FamilyConfig) -> SceneConfig:
        assert isinstance(config, ConveyorConfig)
        height = config.strip_size[2]
        strip = Obstacle(name=STRIP, kind="conveyor", size=config.strip_size, pose=Pose(pos=(0.0, 0.0, 0.5 * height)))
        robots = []
        for i, (sx, sy) in enumerate(((-1, 1), (1, 1), (-1, -1), (1, -1))):
            xy = (sx * config.arm_x, sy * config.arm_y)
            toward_strip = -math.pi / 2 if sy > 0 else math.pi / 2
            robots.append(
                RobotConfig(
                    id=f"r{i}", end_effector=config.end_effector, base=base_pose(xy, 0.0, facing_yaw(toward_strip))
                )
            )
        bases: list[XY] = [(r.base.pos[0], r.base.pos[1]) for r in robots]
        on_strip = Surface.of(strip)
        lo, hi = config.goal_y
        gx = config.goal_x
        outside = [
            Surface.floor((-gx, lo), (gx, hi)),
            Surface.floor((-gx, -hi), (gx, -lo)),
        ]
        n_objects = int(rng.integers(config.objects[0], config.objects[1] + 1))
        layout = Layout(config.clearance)
        objects = []
        for i in range(n_objects):
            size = draw_size(rng, config)
            radius = footprint_radius(size)

            def ok(xy: XY, _: Surface, radius: float = radius, near: list[XY] = bases) -> bool:
                return within_reach(xy, near, *config.reach) and all(
                    horizontal_distance(xy, b) >= config.base_clearance + radius for b in bases
                )

            start = place_box(rng, size, [on_strip], layout, ok, config.placement_tries, f"box {i} start")
            pickers = reaching_bases((start.pos[0], start.pos[1]), bases, *config.reach)

            def ok_goal(xy: XY, s: Surface, pickers: list[XY] = pickers) -> bool:
                return ok(xy, s, near=pickers)

            goal = place_box(rng, size, outside, layout, ok_goal, config.placement_tries, f"box {i} goal")
            objects.append(ObjectConfig(id=f"b{i}", size=size, start=start, goal=goal))
        wx, wy = config.workspace_half
        workspace = Bounds(lo=(-wx, -wy, 0.0), hi=(wx, wy, 1.5))
        return SceneConfig(family="conveyor", robots=robots, objects=objects, obstacles=[strip], workspace=workspace)
