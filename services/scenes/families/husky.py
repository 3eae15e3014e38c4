"""``husky``: two UR5e side by side on a Clearpath Husky, 1–3 boxes moved on a table in front of it.

The Husky (990 × 670 × 390 mm overall, 130 mm ground clearance, 330 mm wheels on a 555 mm track and
512 mm wheelbase) is a chassis box whose top plate carries the arms, two bumpers and four wheel boxes,
all of kind ``husky``. It faces +x at the origin. Both arms stand on one rigid base, so arm–arm
collisions are part of every plan. The drop workspace is the table top: a dropped box stays on it.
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
    horizontal_distance,
    place_box,
    within_reach,
)

CHASSIS = "husky_chassis"
HUSKY_HOME = (-math.pi / 2, -2.0, 2.0, -math.pi / 2, -math.pi / 2, 0.0)
"""The Menagerie home with the elbow raised: the tool hovers 0.32 m in front of the base instead of 0.49 m,
so that an arm waiting at home leaves its neighbour's side of the table free (the arms share one base)."""
TABLE = "table"


@dataclass(frozen=True)
class HuskyConfig(FamilyConfig):
    robots: tuple[int, int] = (2, 2)
    objects: tuple[int, int] = (1, 3)
    chassis_size: tuple[float, float, float] = (0.80, 0.44, 0.24)
    ground_clearance: float = 0.13
    bumpers: bool = True
    wheels: bool = True
    mount_x: float = 0.25
    """Forward position of both arm bases on the top plate (m from the Husky's centre)."""
    mount_spacing: float = 0.36
    """Lateral distance between the two bases (m)."""
    table_gap: float = 0.055
    """Distance from the front bumper to the table's near edge (m)."""
    table_size: tuple[float, float, float] = (0.45, 1.0, 0.40)
    """Depth, width, height of the table (m); a solid block standing on the floor."""
    reach: tuple[float, float] = (0.3, 0.75)
    min_travel: float = 0.15


class HuskyFamily(SceneFamily):
    name = "husky"
    robot_limits = (2, 2)
    object_limits = (1, 3)

    def default_config(self) -> HuskyConfig:
        return HuskyConfig()

    def sample(self, rng: np.random.Generator, config: FamilyConfig) -> SceneConfig:
        assert isinstance(config, HuskyConfig)
        obstacles = husky_obstacles(config)
        table = next(o for o in obstacles if o.name == TABLE)
        top = Surface.of(table)
        plate = config.ground_clearance + config.chassis_size[2]
        yaw = facing_yaw(0.0)
        robots = [
            RobotConfig(
                id=f"r{i}",
                end_effector=config.end_effector,
                base=base_pose((config.mount_x, side * 0.5 * config.mount_spacing), plate, yaw),
                home=HUSKY_HOME,
                mount=CHASSIS,
            )
            for i, side in enumerate((1.0, -1.0))
        ]
        bases: list[XY] = [(r.base.pos[0], r.base.pos[1]) for r in robots]
        n_objects = int(rng.integers(config.objects[0], config.objects[1] + 1))
        layout = Layout(config.clearance)
        objects = []
        for i in range(n_objects):
            size = draw_size(rng, config)

            def ok(xy: XY, _: Surface) -> bool:
                return within_reach(xy, bases, *config.reach)

            start = place_box(rng, size, [top], layout, ok, config.placement_tries, f"box {i} start")
            sxy = (start.pos[0], start.pos[1])

            def ok_goal(xy: XY, s: Surface, sxy: XY = sxy) -> bool:
                return ok(xy, s) and horizontal_distance(xy, sxy) >= config.min_travel

            goal = place_box(rng, size, [top], layout, ok_goal, config.placement_tries, f"box {i} goal")
            objects.append(ObjectConfig(id=f"b{i}", size=size, start=start, goal=goal))
        (cx, cy), (hx, hy) = top.center, top.half
        workspace = Bounds(lo=(cx - hx, cy - hy, 0.0), hi=(cx + hx, cy + hy, 1.5))
        return SceneConfig(family="husky", robots=robots, objects=objects, obstacles=obstacles, workspace=workspace)


def husky_obstacles(config: HuskyConfig) -> list[Obstacle]:
    """The Husky's boxes (chassis, bumpers, wheels) and the table in front of it."""
    lx, wy, hz = config.chassis_size
    zc = config.ground_clearance + 0.5 * hz
    out = [Obstacle(name=CHASSIS, kind="husky", size=(lx, wy, hz), pose=Pose(pos=(0.0, 0.0, zc)))]
    front = 0.5 * lx
    if config.bumpers:
        depth = 0.095
        for tag, sign in (("front", 1.0), ("rear", -1.0)):
            out.append(
                Obstacle(
                    name=f"husky_bumper_{tag}",
                    kind="husky",
                    size=(depth, 0.60, 0.08),
                    pose=Pose(pos=(sign * (0.5 * lx + 0.5 * depth), 0.0, zc)),
                    support=False,
                )
            )
        front += depth
    if config.wheels:
        radius, width, wheelbase, track = 0.165, 0.11, 0.512, 0.555
        for tag, sx, sy in (("fl", 1, 1), ("fr", 1, -1), ("rl", -1, 1), ("rr", -1, -1)):
            out.append(
                Obstacle(
                    name=f"husky_wheel_{tag}",
                    kind="husky",
                    size=(2 * radius, width, 2 * radius),
                    pose=Pose(pos=(sx * 0.5 * wheelbase, sy * 0.5 * track, radius)),
                    support=False,
                )
            )
    depth, width, height = config.table_size
    near = front + config.table_gap
    out.append(
        Obstacle(
            name=TABLE,
            kind="table",
            size=(depth, width, height),
            pose=Pose(pos=(near + 0.5 * depth, 0.0, 0.5 * height)),
        )
    )
    return out
