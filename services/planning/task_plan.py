"""Planning one task sequence, task by task (prioritized), into a Plan and a Trajectory.

``pick`` by robot R: plan to a pre-grasp pose above the box (IK), descend, grasp, lift, carry to above the
goal, descend, release, retreat. A robot that holds its object at the start (a re-planning start) carries
on from the lift. After its last task every robot returns home. Each motion treats every robot planned
before it as a moving obstacle; straight vertical moves wait where the way is blocked. The result is
replayed against MuJoCo's exact geometry (:mod:`services.planning.validation`) before it counts.

Prefixes are cached: planning a sequence that shares its first tasks with one planned before starts from
the state after that common prefix (re-planning only from the first changed task).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from retamp.errors import RetampError
from schemas import SceneConfig, Sequence, Task
from schemas.plan import Action, Plan, RobotPlan
from schemas.trajectory import NOT_HELD, Trajectory
from services.kinematics.frames import ee_world, ik_ee_world, pose_matrix
from services.kinematics.transforms import rigid_inverse, rot_z
from services.kinematics.ur5e import nearest
from services.planning.mj_checker import MjChecker
from services.planning.motion import MotionQuery, StateChecker, densify, min_steps, min_steps_to
from services.planning.search import Outcome
from services.planning.sequences import Reach, SequenceSpace
from services.planning.side_grasps import side_grasps
from services.planning.tracks import PlanState, Track
from services.planning.validation import ValidationReport, validate
from services.planning.world_state import ObjectTimeline, ee_poses7, initial_holdings
from services.scenes.feasibility import grasp_poses
from services.scenes.grasping import Candidate, grasp_candidates, grasp_in_ee, place_candidates, place_frames

Array = NDArray[np.float64]
MotionPlanner = Callable[[MotionQuery], "Array | None"]

APPROACH = 0.10
"""Distance (m) a robot backs off along its tool axis after handing an object over."""
MAX_WAIT = 150
"""Longest wait (steps) before a straight move whose way is blocked."""
MAX_CANDIDATES = 2
"""Grasp, handover or place configurations tried per task, nearest first."""
SHOULDER_HEIGHT = 0.163
"""Height of the UR5e shoulder axis above its mount (m)."""
MEETING_RISE = 0.25
"""A handover happens this far (m) above the higher of the two shoulders."""
MEETING_REACH = (0.0, 0.35, 0.6)
"""Handover points: from midway between the shoulders, these shares of the way towards the workspace centre
(two arms side by side, as on the Husky, cannot meet between their own shoulders)."""


class _TouchWindow:
    """The exact checker, with the object the tool may touch excused only at times in ``[lo, hi)``."""

    def __init__(self, exact: MjChecker, lo: float, hi: float) -> None:
        self.exact, self.lo, self.hi = exact, lo, hi

    def reset(self, state: PlanState) -> None:
        self.exact.reset(state)

    def free(
        self, r: int, q: Array, t: float, held: int = NOT_HELD, ignore: int = NOT_HELD, allow_support: bool = False,
        rel: Array | None = None, static_only: bool = False, alone: bool = False,
    ) -> bool:
        touching = ignore if self.lo <= t < self.hi else NOT_HELD
        return self.exact.free(r, q, t, held, touching, allow_support, rel, static_only, alone)


class TaskPlanningError(RetampError):
    """A task of the sequence could not be planned; the message says which and why."""


class BudgetSpentError(TaskPlanningError):
    """The search's compute budget ran out while this sequence was being planned."""


@dataclass
class PlannedSequence:
    plan: Plan
    trajectory: Trajectory
    report: ValidationReport


class TaskPlanner:
    """Plans sequences of one scene with a given motion planner; implements the search's planner protocol."""

    def __init__(
        self,
        scene: SceneConfig,
        motion: MotionPlanner,
        checker: StateChecker | None = None,
        validate_plans: bool = True,
    ) -> None:
        self.scene = scene
        self.motion = motion
        self.validate_plans = validate_plans
        self.exact = MjChecker(scene)
        self.checker = checker if checker is not None else self.exact
        self.ids = [r.id for r in scene.robots]
        self.objects = [o.id for o in scene.objects]
        self.vmax = np.array([r.vmax for r in scene.robots])
        self.homes = np.array([r.home for r in scene.robots])
        starts = np.array([r.start_q for r in scene.robots])
        held, grasps = initial_holdings(scene)
        self.initial = PlanState.initial(starts, held, grasps)
        self.cache: dict[tuple[tuple[Task, ...], frozenset[str]], PlanState] = {((), frozenset()): self.initial}
        self._candidates: dict[tuple[int, int, str, bytes], list[Candidate]] = {}
        self.last: PlannedSequence | None = None
        self.deadline: float | None = None
        self.task_times: list[float] = []
        """Compute time of every task planned successfully (motions only, validation excluded)."""
        self._side_places: dict[tuple[int, int], bool] = {}
        self._lb_places: dict[tuple[int, int], list[Array]] = {}
        self._meetings: dict[tuple[int, int, int, bytes], list[tuple[list[Array], Candidate, Array]]] = {}

    # -- the search's protocol -------------------------------------------------------------------------
    def plan(self, sequence: Sequence, deadline: float | None = None) -> Outcome:
        self.deadline = deadline
        try:
            planned = self.plan_sequence(sequence)
        except BudgetSpentError as exc:
            self.last = None
            return Outcome(False, None, str(exc), aborted=True)
        except TaskPlanningError as exc:
            self.last = None
            return Outcome(False, None, str(exc))
        self.last = planned
        if not planned.report.ok:
            return Outcome(False, planned.plan.makespan, "validation: " + "; ".join(planned.report.reasons[:3]))
        return Outcome(True, planned.plan.makespan)

    def lower_bound(self, sequence: Sequence) -> float:
        """Largest, over robots, of the straight-line joint-space time through its grasp and place configurations.

        A handover counts only the first robot's way to its grasp: a bound may be loose, never too high.
        """
        cur = {r: self.initial.tracks[r].q_end for r in range(len(self.ids))}
        total = dict.fromkeys(cur, 0.0)
        for task in sequence.tasks:
            r, k = self.ids.index(task.robots[0]), self.objects.index(task.object)
            if self.initial.tracks[r].held[-1] != k:
                grasps = self.candidates(r, k, "start")
                if not grasps:
                    return float("inf")
                best = min(grasps, key=lambda c: min_steps(cur[r], c.q_at, self.vmax[r]))
                total[r] += min_steps(cur[r], best.q_at, self.vmax[r]) + 1
                cur[r] = best.q_at
            if task.type == "handover":
                continue
            places = self._place_candidates_any(r, k)
            if not places:
                return float("inf")
            q_place = min(places, key=lambda q: min_steps(cur[r], q, self.vmax[r]))
            total[r] += min_steps(cur[r], q_place, self.vmax[r]) + 1
            cur[r] = q_place
        for r in cur:
            total[r] += min_steps(cur[r], self.homes[r], self.vmax[r])
        return max(total.values())

    def reach(self) -> dict[str, Reach]:
        """Which robots have a collision-free grasp of each object at its start and at its goal, with every
        other robot standing at its home (where idle robots wait)."""
        at_home = PlanState.initial(self.homes, [NOT_HELD] * len(self.ids))
        self.exact.reset(at_home)

        def clear(r: int, cands: list[Candidate]) -> bool:
            return any(
                self.exact.free(r, c.q_at, 0.0, NOT_HELD, k, False, None) and self.exact.free(r, c.q_above, 0.0)
                for c in cands
            )

        out = {}
        for k, obj in enumerate(self.scene.objects):
            start = {self.ids[r] for r in range(len(self.ids)) if clear(r, self.candidates(r, k, "start"))}
            if obj.held_by is not None:
                start = {obj.held_by}
            goal = {self.ids[r] for r in range(len(self.ids)) if clear(r, self.candidates(r, k, "goal"))}
            out[obj.id] = Reach(start=frozenset(start), goal=frozenset(goal))
        return out

    def share_candidates(self, other: TaskPlanner) -> None:
        """Use ``other``'s candidate caches (grasp, place and handover configurations of the same scene, all
        checked against the scene alone, so they do not depend on the motion planner or the plan state)."""
        if other.scene.content_hash() != self.scene.content_hash():
            raise ValueError("candidates are shared only between planners of one scene")
        self._candidates = other._candidates
        self._meetings = other._meetings
        self._side_places = other._side_places
        self._lb_places = other._lb_places

    def sequence_space(self) -> SequenceSpace:
        """The scene's valid sequences, with this planner's reach and task checks (and its candidates)."""
        return SequenceSpace(self.scene, self.reach(), allow=self.task_possible)

    def task_possible(self, task: Task) -> bool:
        """A cheap necessary condition: for a handover, the second robot can set the object down at its goal
        holding it by a side face turned towards it."""
        if task.type == "pick":
            return True
        r2, k = self.ids.index(task.robots[-1]), self.objects.index(task.object)
        key = (r2, k)
        if key not in self._side_places:
            obj = self.scene.objects[k]
            T_goal = self._goal_frames(k)[0]
            towards = np.asarray(self.scene.robots[r2].base.pos) - T_goal[:3, 3]
            towards[2] = 0.0
            towards /= max(float(np.linalg.norm(towards)), 1e-9)
            self._reset(self.initial)
            self._side_places[key] = any(
                self._ik_pairs(r2, T, held=NOT_HELD, ignore=k, rel=None)
                for T in side_grasps(obj.size, T_goal, towards, self.scene.robots[r2].end_effector)
            )
        return self._side_places[key]

    # -- whole sequences -------------------------------------------------------------------------------
    def plan_sequence(self, sequence: Sequence) -> PlannedSequence:
        return self._assemble(sequence, self.planned_state(sequence))

    def planned_state(self, sequence: Sequence) -> PlanState:
        """The plan state after every task of ``sequence`` and every robot's return home (its tracks and
        events; :meth:`plan_sequence` turns it into a plan and a trajectory)."""
        sequence.check_fits(self.scene)
        tasks = tuple(sequence.tasks)
        keys = [self._prefix_key(tasks, i) for i in range(len(tasks) + 1)]
        n = max(i for i in range(len(tasks) + 1) if keys[i] in self.cache)
        state = self.cache[keys[n]]
        for i in range(n, len(tasks)):
            started = time.perf_counter()
            state = self._task(state, tasks[i], i)
            self.task_times.append(time.perf_counter() - started)
            done = [self.ids.index(r) for r in tasks[i].robots if all(r not in t.robots for t in tasks[i + 1 :])]
            state = self._homes(state, done)
            self.cache[keys[i + 1]] = state
        return self._homes(state, range(len(self.ids)))

    def _prefix_key(self, tasks: tuple[Task, ...], i: int) -> tuple[tuple[Task, ...], frozenset[str]]:
        """A planned prefix depends on its tasks and on which of their robots have gone home after them."""
        later = {r for t in tasks[i:] for r in t.robots}
        return tasks[:i], frozenset(r for t in tasks[:i] for r in t.robots if r not in later)

    def _task(self, state: PlanState, task: Task, index: int) -> PlanState:
        r, k = self.ids.index(task.robots[0]), self.objects.index(task.object)
        if task.type == "pick":
            return self._with_object(
                state, r, k, index, lambda st, rel: self._carry_and_place(st, r, k, rel, index), placeable=True
            )
        r2 = self.ids.index(task.robots[-1])

        def hand_over_and_place(st: PlanState, rel: Array) -> PlanState:
            st, rel2 = self._hand_over(st, r, r2, k, rel, index)
            return self._carry_and_place(st, r2, k, rel2, index)

        return self._with_object(state, r, k, index, hand_over_and_place)

    # -- grasping --------------------------------------------------------------------------------------
    def _with_object(
        self, state: PlanState, r: int, k: int, index: int, then: Callable[[PlanState, Array], PlanState],
        placeable: bool = False,
    ) -> PlanState:
        """Robot r takes object k (or carries on with it), lifts it, and ``then`` finishes the task.

        Grasp configurations are tried nearest first; the first with which the whole task succeeds counts.
        ``placeable``: only grasps with which r itself can set the object down at its goal.
        """
        rid, oid = self.ids[r], self.objects[k]
        track = state.tracks[r]
        if track.held[-1] not in (NOT_HELD, k):
            raise TaskPlanningError(f"task {index}: robot {rid!r} already holds {self.objects[int(track.held[-1])]!r}")
        if track.held[-1] == k:
            return then(state, state.grasp(r, k))
        grasps = self.candidates(r, k, "start")
        if not grasps:
            raise TaskPlanningError(f"task {index}: robot {rid!r} has no collision-free grasp of {oid!r}")
        q0 = track.q_end
        self._reset(state)
        keep = self._placeable(r, k) if placeable else None
        ranked = self._ranked(r, grasps, q0, track.end, NOT_HELD, None, keep=keep)
        if not ranked:
            raise TaskPlanningError(
                f"task {index}: robot {rid!r} has no grasp of {oid!r} with which it can also place it"
            )
        reasons = []
        for cand in ranked:
            try:
                after_grasp, rel = self._reach_and_grasp(state, r, k, cand, index)
                return then(after_grasp, rel)
            except BudgetSpentError:
                raise
            except TaskPlanningError as exc:
                reasons.append(str(exc))
        more = f" (and {len(reasons) - 1} more grasps)" if len(reasons) > 1 else ""
        raise TaskPlanningError(reasons[0] + more)

    def _reach_and_grasp(
        self, state: PlanState, r: int, k: int, cand: Candidate, index: int
    ) -> tuple[PlanState, Array]:
        """Approach, descend, grasp and lift: the state with object k held by r, and its pose in r's EE."""
        rid, oid = self.ids[r], self.objects[k]
        track = state.tracks[r]
        self._reset(state)
        approach = self._motion(self._query(r, track.q_end, track.end, cand.q_above[None]))
        if approach is None:
            raise TaskPlanningError(f"task {index}: no path for {rid!r} to above {oid!r}")
        track = self._append(track, approach, NOT_HELD, "move", oid, index, "approach")
        descend = self._straight(r, track, [cand.q_above, cand.q_at], NOT_HELD, ignore=k, touch="end")
        if descend is None:
            raise TaskPlanningError(f"task {index}: {rid!r} cannot descend onto {oid!r}")
        track = self._append(track, descend, NOT_HELD, "move", oid, index, "descend")
        t_grasp = track.end + 1
        track = self._append(track, np.array([cand.q_at, cand.q_at]), k, "grasp", oid, index, "grasp")
        rel = self._grasp_rel(cand, k)
        lift = self._straight(r, track, [cand.q_at, cand.q_above], k, rel=rel, allow_support=True, ignore=k)
        if lift is None:
            raise TaskPlanningError(f"task {index}: {rid!r} cannot lift {oid!r}")
        track = self._append(track, lift, k, "move", oid, index, "lift")
        state = state.with_track(r, track)
        state = PlanState(state.tracks, state.events.with_pick(k, t_grasp), state.grasps).with_grasp(r, k, rel)
        return state, rel

    # -- handing over ----------------------------------------------------------------------------------
    def _hand_over(
        self, state: PlanState, r1: int, r2: int, k: int, rel1: Array, index: int
    ) -> tuple[PlanState, Array]:
        """R1 carries k to a meeting pose, R2 grasps it from the side, R1 releases and backs off."""
        oid = self.objects[k]
        key = (r1, r2, k, rel1.tobytes())
        if key not in self._meetings:
            self._meetings[key] = self._meeting_candidates(r1, r2, k, rel1)
        meets = self._meetings[key]
        if not meets:
            raise TaskPlanningError(
                f"task {index}: no handover pose of {oid!r} reachable by both {self.ids[r1]!r} and {self.ids[r2]!r}"
            )
        q0, q2 = state.tracks[r1].q_end, state.tracks[r2].q_end

        def ranked(meet: tuple[list[Array], Candidate, Array]) -> tuple[int, Array, Candidate, Array]:
            q1s, cand2, T_obj = meet
            steps = min_steps_to(q0, np.asarray(q1s), self.vmax[r1])
            best = int(np.argmin(steps))  # the first of the nearest, as min() takes it
            return max(int(steps[best]), min_steps(q2, cand2.q_above, self.vmax[r2])), q1s[best], cand2, T_obj

        reasons = []
        for q_h1, cand2, T_obj in _spread(sorted(map(ranked, meets), key=lambda m: m[0]), MAX_CANDIDATES):
            try:
                return self._meet(state, r1, r2, k, rel1, q_h1, cand2, T_obj, index)
            except BudgetSpentError:
                raise
            except TaskPlanningError as exc:
                reasons.append(str(exc))
        more = f" (and {len(reasons) - 1} more handover poses)" if len(reasons) > 1 else ""
        raise TaskPlanningError(reasons[0] + more)

    def _meet(
        self, state: PlanState, r1: int, r2: int, k: int, rel1: Array, q_h1: Array, cand2: Candidate,
        T_obj: Array, index: int,
    ) -> tuple[PlanState, Array]:
        id1, id2, oid = self.ids[r1], self.ids[r2], self.objects[k]
        self._reset(state)
        tr1 = state.tracks[r1]
        carry = self._motion(self._query(r1, tr1.q_end, tr1.end, q_h1[None], held=k, rel=rel1))
        if carry is None:
            raise TaskPlanningError(f"task {index}: no path for {id1!r} carrying {oid!r} to the handover pose")
        tr1 = self._append(tr1, carry, k, "move", oid, index, "carry to handover")
        state = state.with_track(r1, tr1)
        self._reset(state)
        tr2 = state.tracks[r2]
        if tr2.held[-1] != NOT_HELD:
            raise TaskPlanningError(f"task {index}: robot {id2!r} already holds an object")
        tr2 = self._arrive_by(r2, tr2, cand2.q_above, tr1.end, k, index, "approach handover")
        into = self._straight(r2, tr2, [cand2.q_above, cand2.q_at], NOT_HELD, ignore=k, touch="end")
        if into is None:
            raise TaskPlanningError(f"task {index}: {id2!r} cannot reach in to take {oid!r}")
        tr2 = self._append(tr2, into, NOT_HELD, "move", oid, index, "reach in")
        rel2 = rigid_inverse(cand2.T_ee) @ T_obj
        t_take = tr2.end + 1
        tr2 = self._append(tr2, np.array([cand2.q_at, cand2.q_at]), k, "grasp", oid, index, "take over")
        # R1 holds on until R2 has it, then releases and backs off along its tool axis
        hold = self._dwell(r1, tr1, t_take - tr1.end, k, rel=rel1, ignore=k)
        if hold is None:
            raise TaskPlanningError(f"task {index}: {id1!r} cannot hold {oid!r} still for the handover")
        tr1 = self._append(tr1, hold, k, "wait", oid, index, "hold for handover")
        tr1 = self._append(tr1, np.array([q_h1, q_h1]), NOT_HELD, "release", oid, index, "release to partner")
        state = state.with_track(r2, tr2).with_track(r1, tr1).with_grasp(r2, k, rel2)
        self._reset(state)
        T_back = ee_world(self.scene.robots[r1], q_h1)
        T_back[:3, 3] -= T_back[:3, 2] * APPROACH
        q_back = nearest(ik_ee_world(self.scene.robots[r1], T_back), q_h1)
        back = None if q_back is None else self._straight(r1, tr1, [q_h1, q_back], NOT_HELD, ignore=k, touch="start")
        if back is None:
            raise TaskPlanningError(f"task {index}: {id1!r} cannot back off after the handover")
        tr1 = self._append(tr1, back, NOT_HELD, "move", oid, index, "back off")
        # R2 keeps still with the object until R1 is clear
        hold = self._dwell(r2, tr2, tr1.end - tr2.end, k, ignore=k, rel=rel2)
        if hold is None:
            raise TaskPlanningError(f"task {index}: {id2!r} cannot hold {oid!r} still while {id1!r} backs off")
        tr2 = self._append(tr2, hold, k, "wait", oid, index, "wait for partner")
        return state.with_track(r1, tr1).with_track(r2, tr2), rel2

    def _arrive_by(self, r: int, track: Track, goal: Array, t_ready: int, k: int, index: int, label: str) -> Track:
        """Move r to ``goal`` and wait there until ``t_ready``; leave later if waiting there is not free."""
        rid, oid = self.ids[r], self.objects[k]
        reach = self._motion(self._query(r, track.q_end, track.end, goal[None], ignore=k))
        if reach is None:
            raise TaskPlanningError(f"task {index}: no path for {rid!r} to the handover pose")
        arrived = self._append(track, reach, NOT_HELD, "move", oid, index, label)
        wait = self._dwell(r, arrived, t_ready - arrived.end, NOT_HELD, ignore=k)
        if wait is not None:
            return self._append(arrived, wait, NOT_HELD, "wait", oid, index, "wait for handover")
        stay = self._dwell(r, track, t_ready - arrived.end, NOT_HELD)
        if stay is not None:
            later = self._append(track, stay, NOT_HELD, "wait", oid, index, "wait before handover")
            reach = self._motion(self._query(r, later.q_end, later.end, goal[None], ignore=k))
            if reach is not None:
                return self._append(later, reach, NOT_HELD, "move", oid, index, label)
        raise TaskPlanningError(f"task {index}: {rid!r} cannot wait for the handover of {oid!r}")

    def _dwell(
        self, r: int, track: Track, steps: int, held: int, ignore: int = NOT_HELD, rel: Array | None = None
    ) -> Array | None:
        """Robot r standing still for ``steps`` steps from its track's end, checked; ``None`` if it is hit."""
        path = np.repeat(track.q_end[None], max(steps, 0) + 1, axis=0)
        query = self._query(r, path[0], track.end, path[-1:], held, rel, ignore, exact=True)
        return path if query.path_free(path, track.end) else None

    def _meeting_candidates(self, r1: int, r2: int, k: int, rel1: Array) -> list[tuple[list[Array], Candidate, Array]]:
        """Handover poses (:data:`MEETING_REACH`, four turns of the object about z): R1's collision-free
        configurations there, R2's side grasp, the object pose."""
        robots = self.scene.robots
        obj = self.scene.objects[k]
        R0 = pose_matrix(obj.start)[:3, :3]
        shoulder2 = self._shoulder(r2)
        self._reset(self.initial)
        out: list[tuple[list[Array], Candidate, Array]] = []
        for point in self._meeting_points(r1, r2):
            towards2 = shoulder2 - point
            towards2[2] = 0.0
            towards2 /= max(float(np.linalg.norm(towards2)), 1e-9)
            for quarter in range(4):
                T_obj = np.eye(4)
                T_obj[:3, :3] = rot_z(quarter * np.pi / 2) @ R0
                T_obj[:3, 3] = point
                q1s = [q for q in ik_ee_world(robots[r1], T_obj @ rigid_inverse(rel1))
                       if self.exact.free(r1, q, 0.0, k, NOT_HELD, False, rel1, alone=True)]
                if not q1s:
                    continue
                for T_ee2 in side_grasps(obj.size, T_obj, towards2, robots[r2].end_effector):
                    out.extend((q1s, cand, T_obj) for cand in self._ik_pairs(r2, T_ee2, NOT_HELD, k, None))
        return out

    def _meeting_points(self, r1: int, r2: int) -> list[Array]:
        """Where two robots may meet: above their shoulders' midpoint and towards the workspace centre."""
        s1, s2 = self._shoulder(r1), self._shoulder(r2)
        mid = 0.5 * (s1 + s2)
        mid[2] = max(s1[2], s2[2]) + MEETING_RISE
        ws = self.scene.workspace
        centre = 0.5 * (np.asarray(ws.lo) + np.asarray(ws.hi))
        points = []
        for share in MEETING_REACH:
            p = mid.copy()
            p[:2] += share * (centre[:2] - mid[:2])
            points.append(p)
        return points

    def _shoulder(self, r: int) -> Array:
        """World position of robot r's shoulder axis point."""
        return (pose_matrix(self.scene.robots[r].base) @ np.array([0.0, 0.0, SHOULDER_HEIGHT, 1.0]))[:3]

    # -- placing ---------------------------------------------------------------------------------------
    def _carry_and_place(self, state: PlanState, r: int, k: int, rel: Array, index: int) -> PlanState:
        """Carry the held object k to above its goal, set it down, release and retreat."""
        rid, oid = self.ids[r], self.objects[k]
        self._reset(state)
        track = state.tracks[r]
        places = self._place_candidates(r, k, rel)
        if not places:
            raise TaskPlanningError(f"task {index}: robot {rid!r} has no collision-free place pose for {oid!r}")
        q0, t0 = track.q_end, track.end
        reasons = []
        for cand in self._ranked(r, places, q0, t0, k, rel):
            carry = self._motion(self._query(r, q0, t0, cand.q_above[None], held=k, rel=rel))
            if carry is None:
                reasons.append(f"task {index}: no path for {rid!r} carrying {oid!r} to above its goal")
                continue
            tr = track.extended(carry, k, (Action(kind="move", t_start=t0, t_end=t0 + len(carry) - 1, object=oid,
                                                  task=index, label="carry"),))
            down = self._straight(r, tr, [cand.q_above, cand.q_at], k, rel=rel, allow_support=True, ignore=k)
            if down is None:
                reasons.append(f"task {index}: {rid!r} cannot set {oid!r} down")
                continue
            tr = self._append(tr, down, k, "move", oid, index, "place")
            t_release = tr.end + 1
            tr = self._append(tr, np.array([cand.q_at, cand.q_at]), NOT_HELD, "release", oid, index, "release")
            placed = state.with_track(r, tr)
            placed = PlanState(placed.tracks, placed.events.with_place(k, t_release), placed.grasps)
            self._reset(placed)
            up = self._straight(r, tr, [cand.q_at, cand.q_above], NOT_HELD, ignore=k, touch="start")
            if up is None:
                reasons.append(f"task {index}: {rid!r} cannot retreat from {oid!r}")
                continue
            tr = self._append(tr, up, NOT_HELD, "move", oid, index, "retreat")
            return placed.with_track(r, tr)
        raise TaskPlanningError(reasons[0] if reasons else f"task {index}: cannot place {oid!r}")

    # -- homes -----------------------------------------------------------------------------------------
    def _homes(self, state: PlanState, robots: Iterable[int]) -> PlanState:
        """Send ``robots`` home (those already there stay), the one that finished first first."""
        for r in sorted(robots, key=lambda i: state.tracks[i].end):
            track = state.tracks[r]
            if np.array_equal(track.q_end, self.homes[r]):
                continue
            self._reset(state)
            path = self._motion(self._query(r, track.q_end, track.end, self.homes[r][None]))
            if path is None:
                raise TaskPlanningError(f"robot {self.ids[r]!r}: no path home")
            path[-1] = self.homes[r]
            state = state.with_track(r, self._append(track, path, NOT_HELD, "home", None, None, "home"))
        return state

    # -- helpers ---------------------------------------------------------------------------------------
    def _ranked(
        self, r: int, cands: list[Candidate], q0: Array, t0: int, held: int, rel: Array | None,
        keep: Callable[[Candidate], bool] | None = None,
    ) -> list[Candidate]:
        """The :data:`MAX_CANDIDATES` most promising candidates that pass ``keep``: those whose approach pose is
        not blocked by a robot standing still first, then the nearest. ``keep`` is asked in rank order and only
        until enough have passed (it may be costly)."""

        def key(c: Candidate) -> tuple[bool, int]:
            blocked = not self.exact.free(r, c.q_above, float(t0), held, NOT_HELD, False, rel, static_only=True)
            return blocked, min_steps(q0, c.q_above, self.vmax[r])

        ordered = sorted(cands, key=key)
        if keep is None:
            return ordered[:MAX_CANDIDATES]
        return list(itertools.islice(filter(keep, ordered), MAX_CANDIDATES))

    def _placeable(self, r: int, k: int) -> Callable[[Candidate], bool]:
        """Whether robot r, grasping object k with a candidate, can lift it clear and also set it down at its goal
        (both questions reset the checkers to the initial state)."""

        def keep(c: Candidate) -> bool:
            return self._lift_clear(r, k, c) and bool(self._place_candidates(r, k, self._grasp_rel(c, k)))

        return keep

    def _grasp_rel(self, cand: Candidate, k: int) -> Array:
        """The pose of object k in the EE frame when grasped at its start with ``cand``."""
        return grasp_in_ee(cand, self.scene.objects[k].start)

    def _lift_clear(self, r: int, k: int, cand: Candidate) -> bool:
        """Whether robot r holding object k (grasped with ``cand``) is free at the approach pose on the planner's
        checker, robots aside: the carry's motion query starts there."""
        self._reset(self.initial)
        return self.checker.free(r, cand.q_above, 0.0, k, NOT_HELD, False, self._grasp_rel(cand, k), alone=True)

    def _motion(self, query: MotionQuery) -> Array | None:
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise BudgetSpentError("aborted: the search budget ran out while planning this sequence")
        return self.motion(query)

    def _reset(self, state: PlanState) -> None:
        """Point both checkers at ``state``: the planner's (free-space motions) and the exact one."""
        for checker in self._checkers():
            checker.reset(state)

    def _checkers(self) -> list[StateChecker]:
        """The exact checker, and the planner's when it is another: an approach pose must be free in both."""
        return [self.exact] if self.exact is self.checker else [self.exact, self.checker]

    def _query(
        self, r: int, q0: Array, t0: int, goals: Array, held: int = NOT_HELD, rel: Array | None = None,
        ignore: int = NOT_HELD, allow_support: bool = False, exact: bool = False,
    ) -> MotionQuery:
        checker = self.exact if exact else self.checker
        return MotionQuery(
            checker, r, q0, t0, goals, self.vmax[r], held, ignore, rel, allow_support, deadline=self.deadline
        )

    def _straight(
        self, r: int, track: Track, waypoints: list[Array], held: int, ignore: int = NOT_HELD,
        rel: Array | None = None, allow_support: bool = False, touch: Literal["end", "start"] | None = None,
    ) -> Array | None:
        """A straight joint move from the track's end, after the shortest wait that makes it free.

        Checked on MuJoCo's exact geometry: these moves end in contact (grasping, setting down), closer to
        the supports than the conservative sphere model allows. ``touch``: the tool may touch ``ignore`` only
        in the move's last step (``end``: reaching in to grasp) or its first (``start``: backing off after a
        release), as the validation allows it next to a grasp; elsewhere on the move it is an obstacle.
        """
        path = densify(np.array(waypoints), self.vmax[r])
        query = self._query(r, path[0], track.end, path[-1:], held, rel, ignore, allow_support, exact=True)
        blocked: int | None = None
        for wait in range(MAX_WAIT + 1):
            t = track.end + wait
            if touch is not None:
                window = (t + len(path) - 1, math.inf) if touch == "end" else (-math.inf, track.end + 1)
                query.checker = _TouchWindow(self.exact, *window)
            if wait and not query.free_motion(path[0], path[0], t - 1):
                return None
            blocked = query.blocked_step(path, t, blocked)
            if blocked is None:
                return np.concatenate([np.repeat(path[:1], wait, axis=0), path]) if wait else path
        return None

    def _append(
        self, track: Track, path: Array, held: int, kind: str, oid: str | None, index: int | None, label: str
    ) -> Track:
        t0 = track.end
        act = Action(kind=kind, t_start=t0, t_end=t0 + len(path) - 1, object=oid, task=index, label=label)  # type: ignore[arg-type]
        return track.extended(path, held, (act,))

    def candidates(self, r: int, k: int, which: str) -> list[Candidate]:
        """Collision-free grasp configurations (and their approach) of robot r for object k at its start."""
        key = (r, k, which, b"")
        if key not in self._candidates:
            obj = self.scene.objects[k]
            pose = obj.start if which == "start" else obj.goal
            self._reset(self.initial)
            out = []
            for T in grasp_poses(obj.size, pose, self.scene.robots[r].end_effector):
                out.extend(self._ik_pairs(r, T, held=NOT_HELD, ignore=k, rel=None))
            self._candidates[key] = out
        return self._candidates[key]

    def _place_candidates(self, r: int, k: int, rel: Array) -> list[Candidate]:
        key = (r, k, "goal", rel.tobytes())
        if key not in self._candidates:
            self._reset(self.initial)
            robot, goal = self.scene.robots[r], self.scene.objects[k].goal
            self._candidates[key] = place_candidates(robot, goal, rel, *self._pair_tests(r, held=k, ignore=k, rel=rel))
        return self._candidates[key]

    def _place_candidates_any(self, r: int, k: int) -> list[Array]:
        """Place configurations for the lower bound: from each top grasp of the box, without collision checks."""
        if (r, k) not in self._lb_places:
            self._lb_places[(r, k)] = self._place_configurations(r, k)
        return self._lb_places[(r, k)]

    def _place_configurations(self, r: int, k: int) -> list[Array]:
        obj = self.scene.objects[k]
        out = []
        for T_grasp in grasp_poses(obj.size, obj.start, self.scene.robots[r].end_effector):
            rel = rigid_inverse(T_grasp) @ pose_matrix(obj.start)
            for T_obj in self._goal_frames(k):
                out.extend(list(ik_ee_world(self.scene.robots[r], T_obj @ rigid_inverse(rel))))
        return out

    def _goal_frames(self, k: int) -> list[Array]:
        """Where object k is released (:func:`services.scenes.grasping.place_frames`)."""
        return place_frames(self.scene.objects[k].goal)

    def _ik_pairs(self, r: int, T_ee: Array, held: int, ignore: int, rel: Array | None) -> list[Candidate]:
        """Collision-free IK solutions at ``T_ee``, each with its collision-free approach configuration
        (:func:`services.scenes.grasping.grasp_candidates`, the criterion the scene sampler checks too)."""
        return grasp_candidates(self.scene.robots[r], T_ee, *self._pair_tests(r, held, ignore, rel))

    def _pair_tests(
        self, r: int, held: int, ignore: int, rel: Array | None
    ) -> tuple[Callable[[Array], bool], Callable[[Array], bool]]:
        """The tests of a candidate configuration (exact) and of its approach (free on both checkers)."""

        def free_at(q: Array) -> bool:
            return self.exact.free(r, q, 0.0, held, ignore, held != NOT_HELD, rel, alone=True)

        def free_above(q: Array) -> bool:  # the planner's checker first: it is the faster one
            return all(c.free(r, q, 0.0, held, NOT_HELD, False, rel, alone=True) for c in self._checkers()[::-1])

        return free_at, free_above

    def _assemble(self, sequence: Sequence, state: PlanState) -> PlannedSequence:
        makespan = state.horizon()
        steps = makespan + 1
        q, held = state.joint_grid(steps)
        objects = ObjectTimeline(self.scene, state).poses7(steps, q, held)
        traj = Trajectory(
            robot_ids=tuple(self.ids),
            object_ids=tuple(self.objects),
            q=q,
            ee=ee_poses7(self.scene, q),
            objects=objects,
            held=held,
        )
        plan = Plan(
            sequence=sequence,
            robots=[RobotPlan(robot=self.ids[r], actions=list(t.actions)) for r, t in enumerate(state.tracks)],
            makespan=makespan,
        )
        report = validate(self.scene, traj) if self.validate_plans else ValidationReport()
        return PlannedSequence(plan=plan, trajectory=traj, report=report)


def _spread(
    meets: list[tuple[int, Array, Candidate, Array]], n: int
) -> list[tuple[Array, Candidate, Array]]:
    """The first ``n`` of ranked handover candidates, each at a different meeting point while there are
    enough points (what blocks one candidate there usually blocks the others)."""
    seen: set[bytes] = set()
    first: list[tuple[Array, Candidate, Array]] = []
    rest: list[tuple[Array, Candidate, Array]] = []
    for _, q1, cand, T_obj in meets:
        point = np.round(T_obj[:3, 3], 6).tobytes()
        (rest if point in seen else first).append((q1, cand, T_obj))
        seen.add(point)
    return (first + rest)[:n]

