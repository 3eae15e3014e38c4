"""Motion planners by name: each takes a :class:`MotionQuery` and returns a grid path or ``None``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from retamp.errors import UnknownNameError
from services.planning.motion import MotionQuery

MotionPlanner = Callable[[MotionQuery], "NDArray[np.float64] | None"]


def _ompl() -> MotionPlanner:
    from services.planning.ompl_baseline import plan_ompl

    return plan_ompl


_PLANNERS: dict[str, Callable[[], MotionPlanner]] = {"ompl-rrtconnect": _ompl}
DEFAULT_PLANNER = "ompl-rrtconnect"


def planner_names() -> tuple[str, ...]:
    return tuple(sorted(_PLANNERS))


def get_planner(name: str) -> MotionPlanner:
    """The motion planner registered as ``name``; an unknown name lists the known ones."""
    if name not in _PLANNERS:
        raise UnknownNameError("motion planner", name, _PLANNERS)
    return _PLANNERS[name]()
