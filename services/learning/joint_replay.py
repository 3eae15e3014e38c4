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

The *waiting* replay (``waits=True``) keeps what the free one leaves out: the planner's checked contact moves
and dwells, and motions that are straight joint moves checked against the scene and the other robots'
planned motions, after the shortest of :data:`WAITS` that frees them (the real planner searches around a
robot in the way; this one only waits for it to leave). Where no wait frees a motion the planner tries its
other candidates, and a sequence none of them frees is a failure. It carries the arms' interference: on
husky, where two arms on one base decide whether a sequence is planned at all, the sequences it fails on
were the ones the real planner mostly failed on, and its makespans order the rest better than the free
replay's; elsewhere the free replay orders them better. A few hundred milliseconds a sequence (the checks).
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
WAIT_COLUMNS: tuple[str, ...] = ("wspan", "w_fail")
"""The same two of the waiting replay."""
WAITS = (0, 5, 10, 20, 40, 80)
"""Steps the waiting replay's robot stands still before its straight move, tried shortest first."""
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


def _waiting_motion(query: MotionQuery) -> NDArray[np.float64] | None:
    """The straight joint move to the nearest goal after the shortest wait in :data:`WAITS` that leaves the
    whole of it (the wait too) free of the scene and the other robots' planned motions; ``None`` if none does."""
    from services.collision.kernels import path_valid
    from services.planning.fast_checker import FastChecker

    checker = query.checker
    if not isinstance(checker, FastChecker):
        raise TypeError("the waiting replay checks on the compiled collision checker (FastChecker)")
    straight = _straight_motion(query)
    with checker.configured(query.r, query.held, query.rel, query.ignore, query.allow_support) as world:
        for wait in WAITS:
            path = np.ascontiguousarray(np.concatenate([np.repeat(straight[:1], wait, axis=0), straight]))
            if path_valid(world, query.r, path, float(query.t_start), checker.timeline):
                return path
    return None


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
    """The replay of one configuration (``waits``: the waiting one); sequences already timed are remembered
    (the replay is deterministic)."""

    def __init__(self, scene: SceneConfig, waits: bool = False, like: JointReplay | None = None) -> None:
        from services.planning.fast_checker import FastChecker

        self.waits = waits
        planner = TaskPlanner if waits else _UnobstructedPlanner
        motion = _waiting_motion if waits else _straight_motion
        self.planner = planner(scene, motion, FastChecker(scene), validate_plans=False)
        if like is not None:  # the other replay of the scene: the same candidates, generated once
            self.planner.share_candidates(like.planner)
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


_replays: OrderedDict[tuple[str, bool], JointReplay] = OrderedDict()
_replays_lock = threading.Lock()


def replay_of(scene: SceneConfig, waits: bool = False) -> JointReplay:
    """The replay of ``scene`` (``waits``: the waiting one), from the cache of the last :data:`CACHED_SCENES`
    replays."""
    key = (scene.content_hash(), waits)
    with _replays_lock:
        if key in _replays:
            _replays.move_to_end(key)
            return _replays[key]
    with _replays_lock:
        other = _replays.get((key[0], not waits))
    replay = JointReplay(scene, waits, like=other)
    with _replays_lock:
        replay = _replays.setdefault(key, replay)
        while len(_replays) > CACHED_SCENES:
            _replays.popitem(last=False)
    return replay


def joint_columns(scene: SceneConfig, sequences: Iterable[Sequence], waits: bool = False) -> NDArray[np.float32]:
    """B×2: each sequence's replay makespan and failure flag (:data:`JOINT_COLUMNS`; ``waits``: the waiting
    replay's, :data:`WAIT_COLUMNS`)."""
    replay = replay_of(scene, waits)
    spans = np.array([replay.makespan(s) for s in sequences], dtype=np.float64).reshape(-1)
    failed = np.isnan(spans)
    return np.stack([np.where(failed, FAILED_STEPS, spans), failed.astype(np.float64)], axis=-1).astype(np.float32)
