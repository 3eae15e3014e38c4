"""Motion planners by name, each with the state checker it plans on.

``strrt``: ST-RRT* in compiled code on the sphere model (the default). ``ompl-rrtconnect``: OMPL's
RRTConnect in joint space on MuJoCo's exact geometry, then timed on the grid with waits (the baseline).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from retamp.errors import UnknownNameError
from schemas import SceneConfig
from services.planning.motion import MotionQuery, StateChecker

MotionPlanner = Callable[[MotionQuery], "NDArray[np.float64] | None"]


@dataclass(frozen=True)
class PlannerSetup:
    motion: MotionPlanner
    checker: StateChecker


def _strrt(scene: SceneConfig, seed: int) -> PlannerSetup:
    from services.planning.fast_checker import FastChecker
    from services.planning.strrt_motion import StrrtMotionPlanner

    return PlannerSetup(StrrtMotionPlanner(seed=seed), FastChecker(scene))


def _ompl(scene: SceneConfig, seed: int) -> PlannerSetup:
    from services.planning.mj_checker import MjChecker
    from services.planning.ompl_baseline import plan_ompl, seed_ompl

    seed_ompl(seed)
    return PlannerSetup(plan_ompl, MjChecker(scene))


_PLANNERS: dict[str, Callable[[SceneConfig, int], PlannerSetup]] = {"strrt": _strrt, "ompl-rrtconnect": _ompl}
DEFAULT_PLANNER = "strrt"


def planner_names() -> tuple[str, ...]:
    return tuple(sorted(_PLANNERS))


def get_planner(name: str, scene: SceneConfig, seed: int = 0) -> PlannerSetup:
    """The motion planner registered as ``name``, set up for ``scene``; an unknown name lists the known ones."""
    if name not in _PLANNERS:
        raise UnknownNameError("motion planner", name, _PLANNERS)
    return _PLANNERS[name](scene, seed)
