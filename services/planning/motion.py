"""One motion query of one robot, and the grid helpers every motion planner shares."""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from schemas.trajectory import NOT_HELD
from services.planning.tracks import PlanState

Array = NDArray[np.float64]


class StateChecker(Protocol):
    """Validity of one robot's state among the robots of the plan state it was last reset to."""

    def reset(self, state: PlanState) -> None: ...

    def free(
        self,
        r: int,
        q: Array,
        t: float,
        held: int = NOT_HELD,
        ignore: int = NOT_HELD,
        allow_support: bool = False,
        rel: Array | None = None,
        static_only: bool = False,
        alone: bool = False,
    ) -> bool: ...


@dataclass
class MotionQuery:
    """Move robot ``r`` from ``q_start`` at step ``t_start`` to any of ``goals``, carrying ``held``."""

    checker: StateChecker
    r: int
    q_start: Array
    t_start: int
    goals: Array  # (G, 6)
    vmax: Array  # (6,) rad per step
    held: int = NOT_HELD
    ignore: int = NOT_HELD
    rel: Array | None = None
    allow_support: bool = False
    substeps: int = 2
    """States checked per grid step (at the step and in between)."""
    deadline: float | None = None
    """``time.perf_counter()`` past which the planner must give up (the search's budget); none if ``None``."""

    def seconds_left(self, budget_s: float) -> float:
        """``budget_s``, cut to the time left before :attr:`deadline`."""
        if self.deadline is None:
            return budget_s
        return max(0.0, min(budget_s, self.deadline - time.perf_counter()))

    def free(self, q: Array, t: float) -> bool:
        return self.checker.free(self.r, q, t, self.held, self.ignore, self.allow_support, self.rel)

    def static_free(self, q: Array) -> bool:
        return self.checker.free(
            self.r, q, float(self.t_start), self.held, self.ignore, self.allow_support, self.rel, static_only=True
        )

    def free_motion(self, q_a: Array, q_b: Array, t: int) -> bool:
        """The step from ``q_a`` at ``t`` to ``q_b`` at ``t + 1``, checked at ``substeps`` points."""
        for k in range(1, self.substeps + 1):
            f = k / self.substeps
            if not self.free((1 - f) * q_a + f * q_b, t + f):
                return False
        return True

    def static_segment_free(self, q_a: Array, q_b: Array, resolution: float) -> bool:
        n = max(1, math.ceil(float(np.max(np.abs(q_b - q_a))) / resolution))
        return all(self.static_free(q_a + (q_b - q_a) * (i / n)) for i in range(1, n + 1))

    def path_free(self, path: Array, t0: int) -> bool:
        """A grid path starting at step ``t0``, every step and in between."""
        return self.blocked_step(path, t0) is None

    def blocked_step(self, path: Array, t0: int, first: int | None = None) -> int | None:
        """The first blocked step of a grid path starting at step ``t0`` (``-1``: its first state, ``i``: the
        move from ``path[i]`` to ``path[i + 1]``), ``None`` when all is free. Step ``first`` is checked before
        the others: where the path was blocked a moment earlier, it most likely still is."""
        steps = range(-1, path.shape[0] - 1)
        if first is not None and first in steps and not self._step_free(path, t0, first):
            return first
        for i in steps:
            if i != first and not self._step_free(path, t0, i):
                return i
        return None

    def _step_free(self, path: Array, t0: int, i: int) -> bool:
        if i < 0:
            return self.free(path[0], t0)
        return self.free_motion(path[i], path[i + 1], t0 + i)


def min_steps(q_a: Array, q_b: Array, vmax: Array) -> int:
    """Fewest grid steps between two configurations under the per-joint velocity limit."""
    return int(math.ceil(float(np.max(np.abs(q_b - q_a) / vmax)) - 1e-9))


def min_steps_to(q_a: Array, qs: Array, vmax: Array) -> NDArray[np.int64]:
    """:func:`min_steps` from ``q_a`` to each row of ``qs`` (the same numbers, in one pass)."""
    return np.ceil(np.max(np.abs(qs - q_a) / vmax, axis=1) - 1e-9).astype(np.int64)


def densify(waypoints: Array, vmax: Array) -> Array:
    """Resample a joint path onto the grid: linear segments at full speed, every step within ``vmax``."""
    out = [waypoints[0]]
    for a, b in itertools.pairwise(waypoints):
        n = min_steps(a, b, vmax)
        for i in range(1, n + 1):
            out.append(a + (b - a) * (i / n))
        if n == 0 and not np.array_equal(out[-1], b):
            out[-1] = b
    return np.array(out)
