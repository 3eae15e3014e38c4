"""Fast approximate collision checking: spheres on the robots, oriented boxes for everything else.

- :func:`~services.collision.world.build_world` packs a scene (and its compiled MuJoCo model) into a
  :class:`~services.collision.world.World` of flat arrays;
- :mod:`services.collision.kernels` holds the compiled checks: ``check_batch`` (full multi-robot
  states), ``robot_vs_static``, ``robot_vs_robot``, ``held_vs_static``, and for planning against other
  robots' motions ``state_valid`` / ``motion_valid`` with a :class:`~services.collision.kernels.Timeline`;
- :class:`~services.collision.batch.BatchChecker` splits large batches of full states over threads;
- :func:`~services.collision.validation.validate` measures it against MuJoCo's exact geometry.

The model is conservative: every MuJoCo penetration deeper than 1 mm is a collision here too.
"""

from services.collision.kernels import (
    Timeline,
    check_batch,
    check_state,
    empty_timeline,
    held_box_world,
    held_vs_static,
    motion_substeps,
    motion_valid,
    robot_spheres,
    robot_vs_robot,
    robot_vs_static,
    state_valid,
    with_trajectory,
)
from services.collision.world import World, WorldInfo, build_world, set_box_interval, set_held, set_ignored

__all__ = [
    "Timeline",
    "World",
    "WorldInfo",
    "build_world",
    "check_batch",
    "check_state",
    "empty_timeline",
    "held_box_world",
    "held_vs_static",
    "motion_substeps",
    "motion_valid",
    "robot_spheres",
    "robot_vs_robot",
    "robot_vs_static",
    "set_box_interval",
    "set_held",
    "set_ignored",
    "state_valid",
    "with_trajectory",
]
