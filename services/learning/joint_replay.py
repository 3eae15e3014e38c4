"""The joint-space replay: a sequence timed by the task planner itself, every motion a straight joint move.

The derived ``span`` (:mod:`services.learning.derived`) times straight *tool* moves; the planner's makespan is
counted in steps of *joint* motion under each joint's velocity limit, through the grasp, handover and place
configurations the planner chooses (collision-free against the scene, those not blocked by a robot standing
still first, then the nearest; a grasp kept only if its robot can also set the box down). This replay runs
:class:`~services.planning.task_plan.TaskPlanner` on the sequence with those choices unchanged but every
motion a straight joint move that nothing blocks (no search, no waiting for a way to clear; the two robots of
a handover still wait for each other), and reports the plan's makespan. It is the planner's own clock with
the detours and waits left out: it orders the planned candidates of sampled configurations far better than
``span`` (arms side by side on one base move mostly at the wrist and shoulder, which tool distances miss),
except where the arms' interference decides whether and how slowly a sequence is planned, which it leaves
out; it costs the planner's candidate generation (IK and collision checks, once per configuration) and tens
of milliseconds a sequence.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterable
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from schemas import SceneConfig, Sequence
from schemas.trajectory import NOT_HELD
from services.planning.motion import MotionQuery, densify, min_steps_to
from services.planning.task_plan import TaskPlanner, TaskPlanningError
from services.planning.tracks import Track

JOINT_COLUMNS: tuple[str, ...] = ("jspan", "j_fail")
"""``jspan``: the replay's makespan (steps; :data:`FAILED_STEPS` where it finds no way); ``j_fail``: 1 where it
finds none (no collision-free grasp, handover or place configuration for a task), else 0. The same on every
task row."""
FAILED_STEPS = 5000.0
"""``jspan`` of a sequence the replay finds no way for: slower than any sequence it times (hundreds of steps),
so a model whose prior is on ``jspan`` ranks it last (on held-out configurations such sequences were never
planned validly) instead of first."""

CACHED_SCENES = 32
"""Configurations whose replay (candidates and timed sequences) is kept between calls."""
KEPT_PREFIXES = 4096
"""Planned prefixes a replay keeps to start later sequences from (the planner's cache); past it, it starts over."""


def _straight_motion(query: MotionQuery) -> NDArray[np.float64]:
    """A straight joint move at full speed to the nearest goal, checked against nothing."""
    goal = query.goals[int(np.argmin(min_steps_to(query.q_start, query.goals, query.vmax)))]
    return densify(np.array([query.q_start, goal]), query.vmax)


class _UnobstructedPlanner(TaskPlanner):
    """The task planner with its contact moves (descend, lift, place, retreat) straight and never waiting, and
    its robots free to stand still wherever they are (the other robots' straight moves pass through them)."""

    def _straight(
        self, r: int, track: Track, waypoints: list[NDArray[np.float64]], held: int, ignore: int = NOT_HELD,
        rel: NDArray[np.float64] | None = None, allow_support: bool = False,
        touch: Literal["end", "start"] | None = None,
    ) -> NDArray[np.float64]:
        return densify(np.array(waypoints), self.vmax[r])

    def _dwell(
        self, r: int, track: Track, steps: int, held: int, ignore: int = NOT_HELD,
        rel: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        return np.repeat(track.q_end[None], max(steps, 0) + 1, axis=0)


class JointReplay:
    """The replay of one configuration; sequences already timed are remembered (the replay is deterministic)."""

    def __init__(self, scene: SceneConfig) -> None:
        from services.planning.fast_checker import FastChecker

        self.planner = _UnobstructedPlanner(scene, _straight_motion, FastChecker(scene), validate_plans=False)
        self._timed: dict[Sequence, float] = {}
        self._lock = threading.Lock()  # the planner's checkers hold state

    def makespan(self, sequence: Sequence) -> float:
        """Steps until the last robot is home, or NaN where the planner finds no configuration for a task."""
        with self._lock:
            if sequence not in self._timed:
                if len(self.planner.cache) > KEPT_PREFIXES:
                    self.planner.cache = {((), frozenset()): self.planner.initial}
                try:
                    self._timed[sequence] = float(self.planner.planned_state(sequence).horizon())
                except TaskPlanningError:
                    self._timed[sequence] = float("nan")
            return self._timed[sequence]


_replays: OrderedDict[str, JointReplay] = OrderedDict()
_replays_lock = threading.Lock()


def replay_of(scene: SceneConfig) -> JointReplay:
    """The replay of ``scene``, from the cache of the last :data:`CACHED_SCENES` configurations."""
    key = scene.content_hash()
    with _replays_lock:
        if key in _replays:
            _replays.move_to_end(key)
            return _replays[key]
    replay = JointReplay(scene)
    with _replays_lock:
        replay = _replays.setdefault(key, replay)
        while len(_replays) > CACHED_SCENES:
            _replays.popitem(last=False)
    return replay


def joint_columns(scene: SceneConfig, sequences: Iterable[Sequence]) -> NDArray[np.float32]:
    """B×len(JOINT_COLUMNS): each sequence's replay makespan and failure flag."""
    replay = replay_of(scene)
    spans = np.array([replay.makespan(s) for s in sequences], dtype=np.float64).reshape(-1)
    failed = np.isnan(spans)
    return np.stack([np.where(failed, FAILED_STEPS, spans), failed.astype(np.float64)], axis=-1).astype(np.float32)
