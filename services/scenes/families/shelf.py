"""``shelf``: two UR5e on the floor, 1–3 boxes on the levels of a shelf in front, goals on a table behind.

The shelf (kind ``shelf``: two side panels and 2–3 level boards) stands in front of the arms (+x),
open towards them. Grasps are top-down, so a level holds boxes only if the board above it leaves room
for the gripper and the wrist (``level_spacing``) or it is the top board, and only if it is low enough
to reach (``max_level_z``). The arms' home poses face away from each other (±y), clear of the shelf
and of the goal table behind them (−x). Two-finger gripper by default: every box has a horizontal side
the 2F-85 can close across.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from schemas import Bounds, ObjectConfig, Obstacle, Pose, RobotConfig, SceneConfig
from schemas.scene import EndEffector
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

GOAL_TABLE = "goal_table"


@dataclass(frozen=True)
class ShelfConfig(FamilyConfig):
    robots: tuple[int, int] = (2, 2)
    objects: tuple[int, int] = (1, 3)
    end_effector: EndEffector = "gripper"
    arm_y: float = 0.45
    """The bases stand at ``(0, ±arm_y)``."""
    shelf_front: float = 0.30
    """x of the shelf's open front face (m)."""
    shelf_size: tuple[float, float] = (0.30, 1.0)
    """Depth (x) and inner width (y) of the shelf (m)."""
    board_thickness: float = 0.02
    bottom_level: float = 0.05
    """Height (m) of the bottom board's top face."""
    level_spacing: float = 0.55
    levels: tuple[int, int] = (2, 3)
    """Inclusive range of the number of level boards."""
    max_level_z: float = 0.6
    """Levels higher than this (m) hold no boxes: top-down grasps there are out of reach."""
    goal_support: Literal["table", "floor"] = "table"
    goal_area: tuple[float, float, float, float] = (-0.75, -0.35, -0.5, 0.5)
    """x_lo, x_hi, y_lo, y_hi of the goal table top (or floor patch) behind the arms (m)."""
    goal_table_height: float = 0.30
    reach: tuple[float, float] = (0.3, 0.75)
    high_reach: tuple[float, float] = (0.3, 0.6)
    """Reach window for boxes on surfaces above ``high_z``: a top-down gripper reaches less far up there."""
    high_z: float = 0.3
    base_clearance: float = 0.22


class ShelfFamily(SceneFamily):
    name = "shelf"
    robot_limits = (2, 2)
    object_limits = (1, 3)

    def default_config(self) -> ShelfConfig:
        return ShelfConfig()

    def sample(self, rng: np.random.Generator, config: FamilyConfig) -> SceneConfig:
        assert isinstance(config, ShelfConfig)
        n_levels = int(rng.integers(config.levels[0], config.levels[1] + 1))
        obstacles, levels = shelf_obstacles(config, n_levels)
        goal_surface = Surface.floor(
            (config.goal_area[0], config.goal_area[2]), (config.goal_area[1], config.goal_area[3])
        )
        if config.goal_support == "table":
            table = goal_table(config)
            obstacles.append(table)
            goal_surface = Surface.of(table)
        robots = [
            RobotConfig(
                id=f"r{i}",
                end_effector=config.end_effector,
                base=base_pose((0.0, side * config.arm_y), 0.0, facing_yaw(side * np.pi / 2)),
            )
            for i, side in enumerate((1.0, -1.0))
        ]
        bases: list[XY] = [(r.base.pos[0], r.base.pos[1]) for r in robots]
        n_objects = int(rng.integers(config.objects[0], config.objects[1] + 1))
        layout = Layout(config.clearance)
        objects = []
        for i in range(n_objects):
            size = draw_size(rng, config)
            radius = footprint_radius(size)

            def ok(xy: XY, surface: Surface, radius: float = radius, near: list[XY] = bases) -> bool:
                reach = config.high_reach if surface.top > config.high_z else config.reach
                return within_reach(xy, near, *reach) and all(
                    horizontal_distance(xy, b) >= config.base_clearance + radius for b in bases
                )

            start = place_box(rng, size, levels, layout, ok, config.placement_tries, f"box {i} start")
            start_top = start.pos[2] - size[2] / 2
            start_reach = config.high_reach if start_top > config.high_z else config.reach
            pickers = reaching_bases((start.pos[0], start.pos[1]), bases, *start_reach)

            def ok_goal(xy: XY, s: Surface, pickers: list[XY] = pickers) -> bool:
                return ok(xy, s, near=pickers)

            goal = place_box(rng, size, [goal_surface], layout, ok_goal, config.placement_tries, f"box {i} goal")
            objects.append(ObjectConfig(id=f"b{i}", size=size, start=start, goal=goal))
        depth, width = config.shelf_size
        x_lo = min(config.goal_area[0], -config.arm_y)
        half_y = max(0.5 * width, config.arm_y + 0.1)
        workspace = Bounds(lo=(x_lo, -half_y, 0.0), hi=(config.shelf_front + depth, half_y, 1.5))
        return SceneConfig(family="shelf", robots=robots, objects=objects, obstacles=obstacles, workspace=workspace)


def shelf_obstacles(config: ShelfConfig, n_levels: int) -> tuple[list[Obstacle], list[Surface]]:
    """The shelf's boxes, and the top faces of the levels that may hold boxes."""
    depth, width = config.shelf_size
    t = config.board_thickness
    xc = config.shelf_front + 0.5 * depth
    tops = [config.bottom_level + k * config.level_spacing for k in range(n_levels)]
    obstacles = []
    surfaces = []
    for k, top in enumerate(tops):
        thickness = min(t, top)
        board = Obstacle(
            name=f"shelf_board{k}",
            kind="shelf",
            size=(depth, width, thickness),
            pose=Pose(pos=(xc, 0.0, top - 0.5 * thickness)),
        )
        obstacles.append(board)
        if top <= config.max_level_z:
            surfaces.append(Surface.of(board))
    height = tops[-1]
    for tag, sign in (("left", 1.0), ("right", -1.0)):
        obstacles.append(
            Obstacle(
                name=f"shelf_side_{tag}",
                kind="shelf",
                size=(depth, t, height),
                pose=Pose(pos=(xc, sign * 0.5 * (width + t), 0.5 * height)),
                support=False,
            )
        )
    return obstacles, surfaces


def goal_table(config: ShelfConfig) -> Obstacle:
    x_lo, x_hi, y_lo, y_hi = config.goal_area
    h = config.goal_table_height
    return Obstacle(
        name=GOAL_TABLE,
        kind="table",
        size=(x_hi - x_lo, y_hi - y_lo, h),
        pose=Pose(pos=(0.5 * (x_lo + x_hi), 0.5 * (y_lo + y_hi), 0.5 * h)),
    )
