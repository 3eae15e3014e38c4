"""State validity against MuJoCo's exact geometry, for one robot among robots already planned.

Slower than the compiled sphere model (tens of microseconds a state) but exact; the OMPL baseline planner
uses it, and it is the reference the fast model is measured against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from schemas import SceneConfig
from schemas.trajectory import NOT_HELD
from services.planning.mj_state import model_index, set_carried
from services.planning.tracks import PlanState
from services.planning.world_state import ObjectTimeline, holders_of, rest_poses
from services.scenes.builder import build

Array = NDArray[np.float64]
CLEARANCE = 0.002
"""Contacts closer than this (m) count as collisions while planning: a margin over exact touching."""


CACHED_SURROUNDINGS = 4096
"""Surroundings (see ``MjChecker._surroundings``) kept between resets, at most."""


@dataclass(frozen=True)
class _Surroundings:
    qpos: Array
    """qpos with every robot but the querying one at its pose and every object it does not carry placed."""
    held: NDArray[np.int64]
    """What each robot holds at that time, the querying robot's entry replaced by the query's."""
    step: int
    holds_own: bool
    """The query's object is the querying robot's to carry (no other robot of lower index holds it)."""


class MjChecker:
    """Answers "is robot r at q, at time t, free?" with the other robots and objects where the plan puts them."""

    def __init__(self, scene: SceneConfig) -> None:
        self.scene = scene
        self.model = build(scene, visual=False)
        self.model.geom_margin[:] = CLEARANCE
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.index = model_index(m, scene)
        idx = self.index
        # the same tables as Python lists: a query reads a few entries, and list indexing is the fast one
        self._geom_robot: list[int] = idx.geom_robot.tolist()
        self._geom_object: list[int] = idx.geom_object.tolist()
        self._geom_tool: list[bool] = idx.geom_tool.tolist()
        self._geom_support: list[bool] = idx.geom_support.tolist()
        self._geom_wall: list[bool] = idx.geom_wall.tolist()
        self._contype = m.geom_contype.copy()
        self._filtered = bool(np.array_equal(m.geom_contype, m.geom_conaffinity))
        """With symmetric collision bitmasks a pair collides iff its contypes share a bit; clearing the contype
        of every geom outside a query's own keeps exactly the pairs that involve one of its own."""
        self._own_contype: dict[tuple[int, int], NDArray[np.int32]] = {}
        self.n_robots = len(scene.robots)
        self._rest = rest_poses(scene)
        self.state: PlanState | None = None
        self.checks = 0
        self._grid: Array | None = None
        self._held: NDArray[np.int64] | None = None
        self._objects: ObjectTimeline | None = None
        self._step = 0
        self._cache: dict[tuple[int, float, int], _Surroundings] = {}
        self._contype_key: tuple[int, int] | None = None

    def reset(self, state: PlanState) -> None:
        """Plan against ``state``: the tracks of every robot and the object events so far (a plan state is
        immutable: the one already set needs nothing)."""
        if state is self.state:
            return
        self.state = state
        self._cache.clear()
        steps = state.horizon() + 1
        self._grid, self._held = state.joint_grid(steps)
        self._objects = ObjectTimeline(self.scene, state, self._rest)

    def _surroundings(self, r: int, t: float, held: int) -> _Surroundings:
        """Everything but robot ``r`` and what it carries, at time ``t``: the same for every state of ``r`` asked
        about at ``t`` (the candidates of a task, the ranking of its approaches), so it is kept until the next
        reset."""
        key = (r, t, held)
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        assert self._objects is not None and self.state is not None
        m, d = self.model, self.data
        q_all, held_all, step = self._others_at(t)
        held_all = held_all.copy()
        held_all[r] = held
        for i, jadr in enumerate(self.index.robot_qpos):
            d.qpos[jadr] = q_all[i]
        holders = holders_of(held_all, len(self.index.object_qpos))
        carried = []
        for k, adr in enumerate(self.index.object_qpos):
            if holders[k] == r:  # only ``held``: robot r places it per query
                continue
            if holders[k] >= 0:
                carried.append((adr, holders[k], self.state.grasp(holders[k], k)))
            else:
                d.qpos[adr : adr + 7] = self._objects.rest_pose7(k, step)
        if carried:  # the other robots' kinematics place their EE sites; the objects they carry follow them
            mujoco.mj_kinematics(m, d)
            for adr, holder, T_ee_obj in carried:
                set_carried(d, adr, self.index.ee_site[holder], T_ee_obj)
        if len(self._cache) >= CACHED_SURROUNDINGS:
            self._cache.clear()
        out = _Surroundings(d.qpos.copy(), held_all, step, held >= 0 and holders[held] == r)
        self._cache[key] = out
        return out

    def _others_at(self, t: float) -> tuple[Array, NDArray[np.int64], int]:
        assert self._grid is not None and self._held is not None
        last = self._grid.shape[0] - 1
        lo = min(int(math.floor(t)), last)
        hi = min(lo + 1, last)
        f = min(max(t - lo, 0.0), 1.0) if hi > lo else 0.0
        return (1 - f) * self._grid[lo] + f * self._grid[hi], self._held[lo], lo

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
        """Whether robot ``r`` at ``q`` (holding object ``held`` at pose ``rel`` in its EE) is free at ``t``.

        ``ignore``: an object the tool may touch (it is about to grasp it or has just released it);
        ``allow_support``: the held object may touch supports (it is being lifted or set down);
        ``static_only``: ignore the robots that still move after ``t`` and what they carry (for planning paths
        before timing them); idle robots stay obstacles at their pose;
        ``alone``: ignore every other robot and what it carries (static obstacles and resting objects only).
        """
        self.checks += 1
        m, d = self.model, self.data
        around = self._surroundings(r, t, held)
        self._step = around.step
        held_all = around.held
        d.qpos[:] = around.qpos
        d.qpos[self.index.robot_qpos[r]] = q
        if held >= 0 and (rel is not None or around.holds_own):
            # the object robot r carries follows its EE site, which mj_kinematics places
            assert self.state is not None
            mujoco.mj_kinematics(m, d)
            T_ee_obj = rel if rel is not None else self.state.grasp(r, held)
            set_carried(d, self.index.object_qpos[held], self.index.ee_site[r], T_ee_obj)
        if self._filtered and self._contype_key != (r, held):
            m.geom_contype[:] = self._query_contype(r, held)
            self._contype_key = (r, held)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        n = d.ncon
        if n == 0:
            return True
        gr, go, gw = self._geom_robot, self._geom_object, self._geom_wall
        for (g1, g2), dist in zip(d.contact.geom[:n].tolist(), d.contact.dist[:n].tolist(), strict=True):
            if dist >= CLEARANCE or gw[g1] or gw[g2]:
                continue
            if not (gr[g1] == r or gr[g2] == r or (held >= 0 and (go[g1] == held or go[g2] == held))):
                continue
            if alone and self._other_robot_side(r, held_all, g1, g2):
                continue
            if static_only and self._moving_robot_side(r, held_all, around.step, g1, g2):
                continue
            if self._excused(r, held, ignore, allow_support, g1, g2) or self._excused(
                r, held, ignore, allow_support, g2, g1
            ):
                continue
            return False
        return True

    def _query_contype(self, r: int, held: int) -> NDArray[np.int32]:
        """The contypes that let MuJoCo collide only pairs with a geom of robot ``r`` or of the object it holds:
        contacts between other geoms (a resting box on its table) are never asked about."""
        key = (r, held)
        if key not in self._own_contype:
            own = self.index.geom_robot == r
            if held >= 0:
                own |= self.index.geom_object == held
            self._own_contype[key] = np.where(own, self._contype, 0).astype(self._contype.dtype)
        return self._own_contype[key]

    def _other_robot_side(self, r: int, held_all: NDArray[np.int64], g1: int, g2: int) -> bool:
        carried = {int(k) for i, k in enumerate(held_all) if i != r and k >= 0}
        gr, go = self._geom_robot, self._geom_object
        return any((gr[g] >= 0 and gr[g] != r) or go[g] in carried for g in (g1, g2))

    def _moving_robot_side(self, r: int, held_all: NDArray[np.int64], step: int, g1: int, g2: int) -> bool:
        """Whether a contact is with another robot that still moves after ``step`` (or what it carries)."""
        assert self.state is not None
        moving = {i for i, tr in enumerate(self.state.tracks) if i != r and tr.end > step}
        carried = {int(held_all[i]) for i in moving if held_all[i] >= 0}
        return any(self._geom_robot[g] in moving or self._geom_object[g] in carried for g in (g1, g2))

    def _excused(self, r: int, held: int, ignore: int, allow_support: bool, a: int, b: int) -> bool:
        k = self._geom_object[b]
        if k < 0:
            return False
        o, tool = self._geom_robot[a], self._geom_tool[a]
        if o == r and tool and (k == held or k == ignore):
            return True
        if k == held and allow_support and self._geom_support[a]:
            return True
        return k == held and o >= 0 and o != r and tool and self._held_lately(o, k)

    def _held_lately(self, o: int, k: int) -> bool:
        """Whether robot ``o`` held object ``k`` within the last two steps: a handover partner letting go."""
        assert self._held is not None
        step = min(self._step, self._held.shape[0] - 1)
        return bool((self._held[max(0, step - 2) : step + 1, o] == k).any())
