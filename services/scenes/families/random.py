"""``random``: 1–4 UR5e at random floor positions and yaws, 1–4 boxes on the floor within their reach."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas import Bounds, ObjectConfig, RobotConfig, SceneConfig
from services.scenes.families.arms import all_homes_clear, base_pose
from services.scenes.families.base import FamilyConfig, PlacementError, SceneFamily
from services.scenes.families.placement import (
    POSITION_DIGITS,
    XY,
    Layout,
    Surface,
    draw_size,
    draw_yaw,
    footprint_radius,
    horizontal_distance,
    place_box,
    reaching_bases,
    within_reach,
)


@dataclass(frozen=True)
class RandomConfig(FamilyConfig):
    robots: tuple[int, int] = (1, 4)
    objects: tuple[int, int] = (1, 4)
    base_region: float = 0.8
    """Bases are drawn in the square [-base_region, base_region]² (m)."""
    min_base_distance: float = 0.5
    reach: tuple[float, float] = (0.3, 0.75)
    """Box centres lie at a horizontal distance in this range from at least one base."""
    base_clearance: float = 0.22
    """Smallest distance from any base to a box footprint (the upper arm stands ~0.14 m off the axis)."""
    workspace_margin: float = 0.6
    """The drop workspace is the bases' bounding box grown by this much."""
    min_travel: float = 0.2
    """Smallest distance between a box's start and goal."""
    base_tries: int = 500


class RandomFamily(SceneFamily):
    name = "random"
    robot_limits = (1, 4)
    object_limits = (1, 4)

    def default_config(self) -> RandomConfig:
        return RandomConfig()

    def sample(self, rng: np.random.Generator, config: FamilyConfig) -> SceneConfig:
        assert isinstance(config, RandomConfig)
        n_robots = int(rng.integers(config.robots[0], config.robots[1] + 1))
        n_objects = int(rng.integers(config.objects[0], config.objects[1] + 1))
        robots = _bases(rng, config, n_robots)
        bases: list[XY] = [(r.base.pos[0], r.base.pos[1]) for r in robots]
        m = config.workspace_margin
        xs, ys = [b[0] for b in bases], [b[1] for b in bases]
        workspace = Bounds(lo=(min(xs) - m, min(ys) - m, 0.0), hi=(max(xs) + m, max(ys) + m, 1.5))
        floor = Surface.floor((workspace.lo[0], workspace.lo[1]), (workspace.hi[0], workspace.hi[1]))
        layout = Layout(config.clearance)
        objects = []
        for i in range(n_objects):
            size = draw_size(rng, config)
            radius = footprint_radius(size)

            def ok(xy: XY, _: Surface, radius: float = radius) -> bool:
                return within_reach(xy, bases, *config.reach) and all(
                    horizontal_distance(xy, b) >= config.base_clearance + radius for b in bases
                )

            start = place_box(rng, size, [floor], layout, ok, config.placement_tries, f"box {i} start")
            sxy = (start.pos[0], start.pos[1])
            pickers = reaching_bases(sxy, bases, *config.reach)

            def ok_goal(xy: XY, s: Surface, sxy: XY = sxy, pickers: list[XY] = pickers) -> bool:
                return (
                    ok(xy, s)
                    and within_reach(xy, pickers, *config.reach)
                    and horizontal_distance(xy, sxy) >= config.min_travel
                )

            goal = place_box(rng, size, [floor], layout, ok_goal, config.placement_tries, f"box {i} goal")
            objects.append(ObjectConfig(id=f"b{i}", size=size, start=start, goal=goal))
        return SceneConfig(family="random", robots=robots, objects=objects, workspace=workspace)


def _bases(rng: np.random.Generator, config: RandomConfig, n: int) -> list[RobotConfig]:
    """``n`` bases at least ``min_base_distance`` apart whose home poses keep clear of each other."""
    robots: list[RobotConfig] = []
    h = config.base_region
    for _ in range(config.base_tries):
        xy = (round(float(rng.uniform(-h, h)), POSITION_DIGITS), round(float(rng.uniform(-h, h)), POSITION_DIGITS))
        yaw = draw_yaw(rng)
        if any(horizontal_distance(xy, (r.base.pos[0], r.base.pos[1])) < config.min_base_distance for r in robots):
            continue
        robot = RobotConfig(id=f"r{len(robots)}", end_effector=config.end_effector, base=base_pose(xy, 0.0, yaw))
        if not all_homes_clear([*robots, robot]):
            continue
        robots.append(robot)
        if len(robots) == n:
            return robots
    raise PlacementError(f"could not place {n} robot bases in {config.base_tries} tries")
