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

The *waiting* replay (``waits=True``) adds what the free one leaves out, the arms' interference: every
motion is a straight joint move checked against the scene and the other robots' planned motions, started
after the shortest of :data:`WAITS` that frees it, and the contact moves and dwells are checked as the
planner checks them. A move that nothing frees (where the real planner has to search around a robot in the
way, or gives up on a candidate) is made anyway and counted as *blocked*, unless the scene alone blocks it
(a shelf level in the way: on shelf scenes most straight moves that no wait frees are such, and counting
them drowned the robots' interference): ``w_blocked`` says how often the
sequence runs into another robot, ``wspan`` how long it takes with the waits. Failing a sequence at its
first blocked move instead made the replay fail every candidate of most held-out husky configurations,
where the real planner found detours for a third of them, and so told those candidates apart by nothing.
Tens to a couple of hundred milliseconds a sequence (the checks).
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
from services.planning.tracks import PlanState, Track

JOINT_COLUMNS: tuple[str, ...] = ("jspan", "j_fail")
"""``jspan``: the replay's makespan (steps; :data:`FAILED_STEPS` where it finds no way); ``j_fail``: 1 where it
finds none (no collision-free grasp, handover or place configuration for a task), else 0. The same on every
task row."""
WAIT_COLUMNS: tuple[str, ...] = ("wspan", "w_blocked")
"""``wspan``: the waiting replay's makespan (steps; :data:`FAILED_STEPS` where the free replay finds no way);
``w_blocked``: how many of its moves no wait freed (0 where it finds no way). The same on every task row."""
WAIT_REVISION = 2
"""Revision of what :data:`WAIT_COLUMNS` mean, stored with every model trained on them: a model is refused a
ranking by another revision's columns. 2: a move that the scene alone blocks is made at once and not counted
in ``w_blocked`` (1 counted it)."""
BLOCKED = " (blocked)"
"""Appended to the label of an action the waiting replay made although nothing freed it."""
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
    whole of it (the wait too) free of the scene and the other robots' planned motions; ``None`` (blocked) if
    none does. A move that the scene alone blocks is made at once: what goes around the scene is the
    planner's search, which neither replay times, and what the waits and the blocked count measure is the
    other robots."""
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
        if not path_valid(world, query.r, straight, float(query.t_start), checker.nobody):
            return straight  # the scene blocks it, not a robot: the planner's detour, left out as the free replay does
    return None


def _unchecked_straight(waypoints: list[NDArray[np.float64]], vmax: NDArray[np.float64]) -> NDArray[np.float64]:
    return densify(np.array(waypoints), vmax)


def _standing(track: Track, steps: int) -> NDArray[np.float64]:
    return np.repeat(track.q_end[None], max(steps, 0) + 1, axis=0)


class _UnobstructedPlanner(TaskPlanner):
    """The task planner with its contact moves (descend, lift, place, retreat) straight and never waiting, and
    its robots free to stand still wherever they are (the other robots' straight moves pass through them)."""

    def _straight(
        self, r: int, track: Track, waypoints: list[NDArray[np.float64]], held: int, ignore: int = NOT_HELD,
        rel: NDArray[np.float64] | None = None, allow_support: bool = False,
        touch: Literal["end", "start"] | None = None,
    ) -> NDArray[np.float64]:
        return _unchecked_straight(waypoints, self.vmax[r])

    def _dwell(
        self, r: int, track: Track, steps: int, held: int, ignore: int = NOT_HELD,
        rel: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        return _standing(track, steps)


class _WaitingPlanner(TaskPlanner):
    """The task planner with straight motions that wait for the way to clear, its own checked contact moves and
    dwells, and every move that nothing frees made anyway, its action labelled :data:`BLOCKED` (the label
    keeps the count with the plan state, so the planner's prefix cache carries it to later sequences)."""

    _blocked_next = False

    def planned_state(self, sequence: Sequence) -> PlanState:
        self._blocked_next = False  # a sequence given up on after a blocked move left it set
        return super().planned_state(sequence)

    def _motion(self, query: MotionQuery) -> NDArray[np.float64]:
        path = super()._motion(query)  # the waiting motion, the planner's own
        if path is None:
            self._blocked_next = True
            return _straight_motion(query)
        return path

    def _straight(
        self, r: int, track: Track, waypoints: list[NDArray[np.float64]], held: int, ignore: int = NOT_HELD,
        rel: NDArray[np.float64] | None = None, allow_support: bool = False,
        touch: Literal["end", "start"] | None = None,
    ) -> NDArray[np.float64]:
        path = super()._straight(r, track, waypoints, held, ignore, rel, allow_support, touch)
        if path is None:
            self._blocked_next = True
            return _unchecked_straight(waypoints, self.vmax[r])
        return path

    def _dwell(
        self, r: int, track: Track, steps: int, held: int, ignore: int = NOT_HELD,
        rel: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        path = super()._dwell(r, track, steps, held, ignore, rel)
        if path is None:
            self._blocked_next = True
            return _standing(track, steps)
        return path

    def _append(
        self, track: Track, path: NDArray[np.float64], held: int, kind: str, oid: str | None, index: int | None,
        label: str,
    ) -> Track:
        if self._blocked_next:
            self._blocked_next = False
            label += BLOCKED
        return super()._append(track, path, held, kind, oid, index, label)


def blocked_moves(state: PlanState) -> int:
    """Actions of ``state`` that the waiting replay made although nothing freed them."""
    return sum(a.label.endswith(BLOCKED) for track in state.tracks for a in track.actions)


class JointReplay:
    """The replay of one configuration (``waits``: the waiting one); sequences already timed are remembered
    (the replay is deterministic)."""

    def __init__(self, scene: SceneConfig, waits: bool = False, like: JointReplay | None = None) -> None:
        from services.planning.fast_checker import FastChecker

        self.waits = waits
        planner = _WaitingPlanner if waits else _UnobstructedPlanner
        motion = _waiting_motion if waits else _straight_motion
        self.planner = planner(scene, motion, FastChecker(scene), validate_plans=False)
        if like is not None:  # the other replay of the scene: the same candidates, generated once
            self.planner.share_candidates(like.planner)
        self._timed: dict[Sequence, tuple[float, int]] = {}
        self._lock = threading.Lock()  # the planner's checkers hold state

    def makespan(self, sequence: Sequence) -> float:
        """Steps until the last robot is home, or NaN where the planner finds no configuration for a task."""
        return self.timing(sequence)[0]

    def timing(self, sequence: Sequence) -> tuple[float, int]:
        """The makespan (NaN where the planner finds no configuration for a task) and the blocked moves (0
        in the free replay)."""
        with self._lock:
            if sequence not in self._timed:
                if len(self.planner.cache) > KEPT_PREFIXES:
                    self.planner.cache = {((), frozenset()): self.planner.initial}
                try:
                    state = self.planner.planned_state(sequence)
                    self._timed[sequence] = (float(state.horizon()), blocked_moves(state))
                except TaskPlanningError:
                    self._timed[sequence] = (float("nan"), 0)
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
    """B×2: each sequence's replay makespan and failure flag (:data:`JOINT_COLUMNS`), or with ``waits`` the
    waiting replay's makespan and blocked moves (:data:`WAIT_COLUMNS`)."""
    replay = replay_of(scene, waits)
    timings = np.array([replay.timing(s) for s in sequences], dtype=np.float64).reshape(-1, 2)
    failed = np.isnan(timings[:, 0])
    second = timings[:, 1] if waits else failed.astype(np.float64)
    return np.stack([np.where(failed, FAILED_STEPS, timings[:, 0]), second], axis=-1).astype(np.float32)
