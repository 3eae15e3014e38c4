"""What has been planned so far: per robot, a joint path on the grid; per object, when it moves.

Prioritized planning fixes each robot's path once planned; robots planned later treat it as a moving
obstacle, and a robot past the end of its path stays where it is.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from schemas.plan import Action
from schemas.trajectory import NOT_HELD

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Track:
    """One robot's planned grid path from step 0: ``q[t]`` and the object held at each step."""

    q: Array  # (T, 6)
    held: NDArray[np.int64]  # (T,)
    actions: tuple[Action, ...] = ()

    @property
    def end(self) -> int:
        return int(self.q.shape[0]) - 1

    @property
    def q_end(self) -> Array:
        return self.q[-1]

    def extended(self, path: Array, held: int, actions: tuple[Action, ...] = ()) -> Track:
        """This track followed by ``path`` (whose first row is the current last state), holding ``held``."""
        if path.shape[0] <= 1:
            return replace(self, actions=self.actions + actions)
        tail = path[1:]
        return Track(
            q=np.concatenate([self.q, tail]),
            held=np.concatenate([self.held, np.full(tail.shape[0], held, dtype=np.int64)]),
            actions=self.actions + actions,
        )


@dataclass(frozen=True)
class ObjectEvents:
    """When each object leaves its start (grasped) and when it arrives at its goal (released)."""

    picked: dict[int, int] = field(default_factory=dict)
    placed: dict[int, int] = field(default_factory=dict)

    def with_pick(self, k: int, t: int) -> ObjectEvents:
        return ObjectEvents({**self.picked, k: t}, dict(self.placed))

    def with_place(self, k: int, t: int) -> ObjectEvents:
        return ObjectEvents(dict(self.picked), {**self.placed, k: t})


@dataclass(frozen=True)
class PlanState:
    """Tracks of every robot plus object events: everything the next task is planned against."""

    tracks: tuple[Track, ...]
    events: ObjectEvents
    grasps: tuple[tuple[int, int, Array], ...] = ()
    """(robot, object, pose of the object in the robot's EE frame) for every grasp made so far."""

    @staticmethod
    def initial(starts: Array, held: list[int], grasps: tuple[tuple[int, int, Array], ...] = ()) -> PlanState:
        tracks = tuple(
            Track(q=starts[r][None, :].copy(), held=np.array([held[r]], dtype=np.int64)) for r in range(len(held))
        )
        return PlanState(tracks=tracks, events=ObjectEvents(), grasps=grasps)

    def with_track(self, r: int, track: Track) -> PlanState:
        tracks = list(self.tracks)
        tracks[r] = track
        return replace(self, tracks=tuple(tracks))

    def with_grasp(self, r: int, k: int, rel: Array) -> PlanState:
        kept = tuple(g for g in self.grasps if not (g[0] == r and g[1] == k))
        return replace(self, grasps=(*kept, (r, k, rel)))

    def grasp(self, r: int, k: int) -> Array:
        for gr, gk, rel in self.grasps:
            if gr == r and gk == k:
                return rel
        raise KeyError((r, k))

    def horizon(self) -> int:
        return max(t.end for t in self.tracks)

    def joint_grid(self, steps: int) -> tuple[Array, NDArray[np.int64]]:
        """All robots' joints (steps, R, 6) and held objects (steps, R), each held at its last state."""
        R = len(self.tracks)
        q = np.empty((steps, R, 6))
        held = np.full((steps, R), NOT_HELD, dtype=np.int64)
        for r, tr in enumerate(self.tracks):
            n = min(steps, tr.q.shape[0])
            q[:n, r] = tr.q[:n]
            q[n:, r] = tr.q[-1]
            held[:n, r] = tr.held[:n]
            held[n:, r] = tr.held[-1]
        return q, held
