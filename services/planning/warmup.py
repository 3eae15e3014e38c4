"""Compile the planner's kernels before a search starts its clock.

The numba kernels compile on their first call in a process: about a minute and a half on a fresh machine,
a second or two once numba's on-disk cache is warm. Search budgets are wall-clock, so a process whose first
search paid for the compilation would spend its whole budget on it and find nothing. Planning one tiny
scene first, outside any budget, moves that cost out of every search.
"""

from __future__ import annotations

from schemas import Bounds, ObjectConfig, Pose, RobotConfig, SceneConfig

_compiled = False


def compile_scene() -> SceneConfig:
    """Two arms facing each other (a vacuum tool and a gripper) whose boxes swap sides: their straight
    paths cross, so the second arm's moves need the space-time search and not only straight moves."""
    facing = (0.0, 0.0, 0.0, 1.0)  # yaw of pi
    return SceneConfig(
        family="random",
        seed=0,
        robots=[
            RobotConfig(id="vacuum", base=Pose(pos=(0.0, 0.0, 0.0))),
            RobotConfig(id="gripper", end_effector="gripper", base=Pose(pos=(1.1, 0.0, 0.0), quat=facing)),
        ],
        objects=[
            ObjectConfig(
                id="a", size=(0.06, 0.06, 0.06), start=Pose(pos=(0.45, 0.25, 0.03)), goal=Pose(pos=(0.65, -0.25, 0.03))
            ),
            ObjectConfig(
                id="b", size=(0.06, 0.06, 0.06), start=Pose(pos=(0.65, 0.25, 0.03)), goal=Pose(pos=(0.45, -0.25, 0.03))
            ),
        ],
        workspace=Bounds(lo=(-1.0, -1.0, 0.0), hi=(2.1, 1.0, 1.5)),
    )


def ensure_compiled() -> None:
    """Plan :func:`compile_scene` once per process (its result is discarded)."""
    global _compiled
    if _compiled:
        return
    _compiled = True
    from services.planning.plan_scene import plan_scene

    for _ in plan_scene(compile_scene(), None, "greedy", 600.0, 1, 0, compile_first=False):
        break
