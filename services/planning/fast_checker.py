"""State validity on the compiled sphere model: the same questions as :class:`MjChecker`, answered fast.

It keeps one collision world of the scene and, for the plan state it is reset to, a timeline of every
robot's track (what ST-RRT* plans against) and the time intervals in which each object rests at its start
or at its goal. Per query it configures the querying robot: the box it holds, and the object it may touch.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from numpy.typing import NDArray

from schemas import SceneConfig
from schemas.trajectory import NOT_HELD
from services.collision.kernels import Timeline, empty_timeline, state_valid, with_trajectory
from services.collision.world import IGNORE, World, build_world, set_box_interval, set_held
from services.planning.tracks import PlanState, Track
from services.scenes.builder import build

Array = NDArray[np.float64]


class FastChecker:
    """Answers "is robot r at q, at time t, free?" on the sphere model, against the tracks of a plan state."""

    def __init__(self, scene: SceneConfig) -> None:
        self.scene = scene
        self.world, self.info = build_world(scene, build(scene, visual=False))
        self.halves = [np.asarray(o.size, dtype=np.float64) / 2 for o in scene.objects]
        self.object_ids = [o.id for o in scene.objects]
        self._timeline: Timeline = empty_timeline(self.world, 512)
        self._synced = True
        self._static: Timeline = empty_timeline(self.world, 1)
        self.nobody: Timeline = empty_timeline(self.world, 1)
        """A timeline with no robot in it: the scene alone."""
        self.state: PlanState | None = None
        self.checks = 0
        self._min_link = self.world.box_min_link.copy()
        self._applied: list[tuple[Track, tuple[Array, ...]] | None] = [None] * len(scene.robots)
        """Per robot, the track (and its grasps) its timeline rows hold: an unchanged track is not refilled."""

    def reset(self, state: PlanState) -> None:
        """Plan against ``state``: every robot's track as the timeline, objects where the events put them (a plan
        state is immutable: the one already set needs nothing). The timeline rows are written when a query
        first needs them: a query of a robot alone (a grasp candidate) needs none of them."""
        if state is self.state:
            return
        self.state = state
        self._synced = False
        ev = state.events
        for k, oid in enumerate(self.object_ids):
            start_box = self.info.object_start.get(oid)
            goal_box = self.info.object_goal[oid]
            if start_box is not None:
                if k in ev.picked:
                    set_box_interval(self.world, start_box, -math.inf, ev.picked[k] - 1e-6)
                elif self.scene.objects[k].held_by is not None:
                    self.world.box_on[start_box] = False
                else:
                    set_box_interval(self.world, start_box, -math.inf, math.inf)
            if k in ev.placed:
                set_box_interval(self.world, goal_box, float(ev.placed[k]), math.inf)
            else:
                self.world.box_on[goal_box] = False

    @property
    def timeline(self) -> Timeline:
        """Every robot's track of the state last reset to, with what it holds per step."""
        self._sync()
        return self._timeline

    def _sync(self) -> None:
        """Write the rows of the tracks that changed since they were last written (both timelines)."""
        if self._synced or self.state is None:
            return
        state, tl, static = self.state, self._timeline, self._static
        for o, track in enumerate(state.tracks):
            rels = tuple(rel for r, _, rel in state.grasps if r == o)
            if not self._same(o, track, rels):  # else its rows of both timelines hold this track already
                holdings = self._holdings(state, o, track.held)
                keep = self._kept_prefix(tl, o, track, holdings)
                tl = with_trajectory(self.world, tl, o, track.q, *holdings, keep=keep)
                static = with_trajectory(
                    self.world, static, o, track.q[-1:], *self._holdings(state, o, track.held[-1:])
                )
                self._applied[o] = (track, rels)
        self._timeline, self._static = tl, static
        self._synced = True

    def _holdings(self, state: PlanState, o: int, held: NDArray[np.int64]) -> tuple[NDArray[np.bool_], Array, Array]:
        """Per step of robot ``o``: whether it holds an object, its pose in the EE frame, its half extents."""
        on = held >= 0
        hT = np.tile(np.eye(4), (len(held), 1, 1))
        hh = np.zeros((len(held), 3))
        for k in np.unique(held[on]).tolist():
            steps = held == k
            hT[steps] = state.grasp(o, k)
            hh[steps] = self.halves[k]
        return on, hT, hh

    def _kept_prefix(
        self, tl: Timeline, o: int, track: Track, holdings: tuple[NDArray[np.bool_], Array, Array]
    ) -> int:
        """How many first steps of ``track`` robot ``o``'s timeline rows hold already: all of the track applied
        before when ``track`` extends it with the same joints, holdings and grasps (their bounds stay)."""
        applied = self._applied[o]
        if applied is None:
            return 0
        m = applied[0].q.shape[0]
        on, hT, hh = holdings
        same = (
            m <= track.q.shape[0]
            and np.array_equal(track.q[:m], tl.q[o, :m])
            and np.array_equal(on[:m], tl.held_on[o, :m])
            and np.array_equal(hT[:m], tl.held_pose[o, :m])
            and np.array_equal(hh[:m], tl.held_h[o, :m])
        )
        return m if same else 0

    def _same(self, o: int, track: Track, rels: tuple[Array, ...]) -> bool:
        applied = self._applied[o]
        if applied is None or applied[0] is not track or len(applied[1]) != len(rels):
            return False
        return all(a is b for a, b in zip(applied[1], rels, strict=True))

    @contextmanager
    def configured(
        self, r: int, held: int, rel: Array | None, ignore: int, allow_support: bool
    ) -> Iterator[World]:
        """The world set up for robot ``r``: holding ``held`` (unless it is being set down), ignoring ``ignore``."""
        if held != NOT_HELD and rel is not None and not allow_support:
            set_held(self.world, r, rel, self.halves[held])
        else:
            set_held(self.world, r, None)
        touched = []
        for k in {ignore, held} - {NOT_HELD}:
            oid = self.object_ids[k]
            for b in (self.info.object_start.get(oid), self.info.object_goal[oid]):
                if b is not None:
                    touched.append(b)
                    self.world.box_min_link[r, b] = IGNORE
        try:
            yield self.world
        finally:
            for b in touched:
                self.world.box_min_link[r, b] = self._min_link[r, b]
            set_held(self.world, r, None)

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
    ) -> bool:
        """Whether robot ``r`` at ``q`` is free at ``t``; the arguments mean what they mean for ``MjChecker``."""
        self.checks += 1
        timeline = self._static_for(r, t, alone) if static_only or alone else self.timeline
        with self.configured(r, held, rel, ignore, allow_support) as world:
            return bool(state_valid(world, r, np.ascontiguousarray(q, dtype=np.float64), float(t), timeline))

    def _static_for(self, r: int, t: float, alone: bool) -> Timeline:
        """Robots idle from ``t`` on stay obstacles at their final state; robots still moving are left out."""
        assert self.state is not None
        if not alone:
            self._sync()
        tl = self._static
        for o, track in enumerate(self.state.tracks):
            if o != r and (alone or track.end > t):
                tl.n_steps[o] = 0
            elif o != r:
                tl.n_steps[o] = 1
        return tl
