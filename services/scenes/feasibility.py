"""Is a scene feasible to start with? Contacts, supports, held grasps and reachability, with reasons.

:func:`check` runs four checks on the exact MuJoCo geometry (built with ``visual=False``):

1. *Contacts*, at the start (robots at ``start_q``, boxes at their starts) and at the end (robots at
   ``home``, boxes at their goals): a robot may touch nothing except, with its tool, the box it holds;
   boxes may touch each other and obstacles, but not sink more than :data:`PENETRATION_TOL` into them;
   no box may touch a workspace wall, except a held one at the start: the walls do not catch a box
   while it is held (as in simulation), so a box carried over a wall is fine until it is released.
2. *Supports*: every box not held rests, at its start and at its goal, on the floor or on an obstacle
   with ``support=True``: its lowest corner within :data:`REST_TOL` of the support's top face and its
   centre above that face. Tilted boxes (after a drop) count by their lowest corner.
3. *Held boxes*: a box with ``held_by`` sits where its holder's EE frame at ``start_q`` and its
   ``grasp`` put it.
4. *Reachability*: every start (of a box not held) and every goal has a top-down grasp
   (:func:`grasp_poses`) of some robot that the planner can use
   (:func:`services.scenes.grasping.grasp_candidates`): an IK solution that is collision-free, the other
   robots at their start and the grasped box excluded from the check with the grasping robot's tool, and
   on its IK branch an approach configuration that is collision-free; both kept
   :data:`REACH_CLEARANCE` from everything, as the planner keeps them.

Reasons name the object, the pose with its coordinates and the robots tried.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict

from retamp.errors import UnknownNameError
from schemas import ObjectConfig, Pose, RobotConfig, SceneConfig
from services.kinematics import TOOL_OFFSET, ee_world, matrix_to_pose, pose_error, pose_matrix, quat_to_matrix
from services.scenes.builder import FINGER_AXIS, arm_joints, build, initial_data, object_joint
from services.scenes.grasping import grasp_candidates, grasp_in_ee, place_candidates
from services.scenes.sphere_check import SphereCheck

PENETRATION_TOL = 1e-3
"""Deepest allowed penetration (m) of a box into a box, an obstacle or the floor."""
REST_TOL = 2e-3
"""Largest gap (m) between a resting box's lowest corner and its support's top face."""
HOLD_TOL = (2e-3, math.radians(1.0))
"""Largest position (m) and rotation (rad) error of a held box against its holder's grasp."""
GRIPPER_STROKE = 0.085
"""Opening of the Robotiq 2F-85 (m)."""
MAX_GRASP_WIDTH = 0.075
"""Widest box side (m) the gripper closes across: the stroke less 5 mm on each side."""
GRASP_DEPTH = 0.025
"""How far (m) below the grasped face the gripper's EE (the 2F-85 pinch point) goes."""
FINGERTIP_BELOW_EE = 0.005
"""The pads reach this far (m) beyond the pinch point, rounded up from the Menagerie model."""
FLOOR_CLEARANCE = 0.005
"""Gap (m) kept between the fingertips and the bottom of the grasped box."""
MAX_REACH = 1.35
"""No UR5e EE point lies farther than this (m) from the shoulder, whatever the tool: IK is skipped."""
SHOULDER_HEIGHT = 0.163
REACH_CLEARANCE = 0.002
"""Gap (m) a grasp and its approach configuration keep from everything they must not touch: the planner's
clearance, so that a reachable box is one the planner can grasp."""
_CLOSING = int(np.argmax(np.abs(FINGER_AXIS)))
"""Index (0 x, 1 y) of the EE axis along which the gripper closes."""
assert _CLOSING in (0, 1), "the fingers must close across the EE z axis"

Which = Literal["start", "goal"]


class FeasibilityReport(BaseModel):
    """The outcome of :func:`check`: ``ok`` exactly when ``reasons`` is empty."""

    model_config = ConfigDict(frozen=True)

    ok: bool
    checks: list[str]
    reasons: list[str]


def grasp_poses(size: tuple[float, float, float], pose: Pose, end_effector: str) -> list[np.ndarray]:
    """Top-down EE poses (4×4, world) that grasp a box of ``size`` at ``pose`` through its most upward face.

    The EE z axis points into that face (world −z for an upright box). ``vacuum``: the EE origin at the
    face centre, x along either face axis, both signs (the box yaw + k·π/2). ``gripper``: the closing
    axis (:data:`services.scenes.builder.FINGER_AXIS`, EE x) across each face side of at most
    :data:`MAX_GRASP_WIDTH`, both signs, the EE :data:`GRASP_DEPTH` below the face (less for flat boxes).
    """
    R = quat_to_matrix(pose.quat)
    p = np.asarray(pose.pos, dtype=np.float64)
    half = 0.5 * np.asarray(size, dtype=np.float64)
    up = R[2, :]
    normal_axis = int(np.argmax(np.abs(up)))
    n = math.copysign(1.0, float(up[normal_axis])) * R[:, normal_axis]
    z = -n
    face = p + n * half[normal_axis]
    in_face = [a for a in range(3) if a != normal_axis]
    if end_effector not in TOOL_OFFSET:
        raise UnknownNameError("end effector", end_effector, TOOL_OFFSET)
    if end_effector == "vacuum":
        axes, origin = in_face, face
    else:
        axes = [a for a in in_face if size[a] <= MAX_GRASP_WIDTH]
        depth = min(GRASP_DEPTH, size[normal_axis] - FINGERTIP_BELOW_EE - FLOOR_CLEARANCE)
        origin = face + z * max(depth, 0.0)
    return [grasp_frame(z, sign * R[:, a], origin) for a in axes for sign in (1.0, -1.0)]


def grasp_frame(z: np.ndarray, along: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """The EE pose (4×4) with its z axis ``z``, its closing axis (:data:`FINGER_AXIS`) along the face axis
    ``along`` (for the gripper: the fingers close across it) and its origin at ``origin``."""
    T = np.eye(4)
    if _CLOSING == 0:
        T[:3, 0], T[:3, 1] = along, np.cross(z, along)
    else:
        T[:3, 0], T[:3, 1] = np.cross(along, z), along
    T[:3, 2], T[:3, 3] = z, origin
    return T


def check(scene: SceneConfig, model: mujoco.MjModel | None = None) -> FeasibilityReport:
    """Check that ``scene`` is feasible to start with (see the module docstring); never raises on a
    bad scene, it reports it. ``model`` may be a model built from this scene, to skip the build."""
    world = _World(scene, model)
    reasons: list[str] = []
    checks = [
        f"start contacts ({len(scene.robots)} robots at start joints, {len(scene.objects)} boxes at starts, "
        f"{len(scene.obstacles)} obstacles): robots touch nothing, boxes sink ≤ {PENETRATION_TOL * 1e3:.0f} mm",
        "goal contacts (robots at home, boxes at goals): same rules",
        "workspace: every goal centre and every start centre of a box not held inside the workspace bounds",
        f"supports: every box not held rests on the floor or a support obstacle at start and goal "
        f"(gap ≤ {REST_TOL * 1e3:.0f} mm, centre over the support)",
        "reachability: a top-down grasp with a collision-free IK solution and approach of some robot at every "
        f"start and goal (clearance {REACH_CLEARANCE * 1e3:.0f} mm)",
    ]
    both: tuple[Which, ...] = ("start", "goal")
    for obj in scene.objects:
        for which in both[1:] if obj.held_by is not None else both:
            pose = _pose(obj, which)
            if not scene.workspace.contains(pose.pos):
                reasons.append(
                    f"object {obj.id!r} {which} {_at(pose)} lies outside the workspace "
                    f"{_at_xyz(scene.workspace.lo)}–{_at_xyz(scene.workspace.hi)}"
                )
    reasons += world.contact_reasons("start")
    reasons += world.contact_reasons("goal")
    for obj in scene.objects:
        if obj.held_by is None:
            reasons += _rest_reasons(scene, obj, "start")
        reasons += _rest_reasons(scene, obj, "goal")
    if any(o.held_by is not None for o in scene.objects):
        checks.append(f"held boxes: start pose = holder EE · grasp (within {HOLD_TOL[0] * 1e3:.0f} mm, 1°)")
        reasons += _held_reasons(scene)
    for obj in scene.objects:
        for which in both[1:] if obj.held_by is not None else both:
            reach = world.reach(obj, which, first_only=True)
            if not reach.robots:
                reasons.append(
                    f"object {obj.id!r} {which} {_at(_pose(obj, which))}: no collision-free IK for any of "
                    f"{', '.join(r.id for r in scene.robots)} ({reach.summary()})"
                )
    return FeasibilityReport(ok=not reasons, checks=checks, reasons=reasons)


def reachable_robots(
    scene: SceneConfig, object_id: str, which: Which, model: mujoco.MjModel | None = None
) -> list[str]:
    """Ids of the robots with a top-down grasp of the object at its start or goal that the planner can use
    (collision-free, with a collision-free approach)."""
    obj = scene.object(object_id)
    found = set(_World(scene, model).reach(obj, which, first_only=False).robots)
    return [r.id for r in scene.robots if r.id in found]


def pick_and_place_robots(scene: SceneConfig, model: mujoco.MjModel | None = None) -> dict[str, list[str]]:
    """Per object id, the robots that can take it at its start and set it down at its goal by themselves,
    by the planner's criterion: a grasp candidate whose approach is free on the exact geometry and on the
    planner's sphere model (:class:`~services.scenes.sphere_check.SphereCheck`), also with the box held
    there (where the carry starts), and with that very grasp a place candidate at the goal whose
    configuration is free holding the box (which may touch its support) and whose approach is free on
    both models. Each robot alone, the boxes at their starts; clearance :data:`REACH_CLEARANCE`."""
    world = _World(scene, model)
    spheres = SphereCheck(scene, world.model)
    return {obj.id: world.pick_and_place(obj, spheres) for obj in scene.objects}


def _pose(obj: ObjectConfig, which: Which) -> Pose:
    return obj.start if which == "start" else obj.goal


def _at(pose: Pose) -> str:
    return _at_xyz(pose.pos)


def _at_xyz(p: Iterable[float]) -> str:
    x, y, z = p
    return f"({x:.2f}, {y:.2f}, {z:.2f})"


def _corners(size: Iterable[float], pose: Pose) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    local = signs * (0.5 * np.asarray(list(size), dtype=np.float64))
    return np.asarray(pose.pos) + local @ quat_to_matrix(pose.quat).T


@dataclass(frozen=True)
class _Top:
    name: str
    z: float
    pose: Pose | None
    half: tuple[float, float]

    def over(self, point: np.ndarray) -> bool:
        if self.pose is None:
            return True
        local = quat_to_matrix(self.pose.quat).T @ (point - np.asarray(self.pose.pos))
        return abs(local[0]) <= self.half[0] + REST_TOL and abs(local[1]) <= self.half[1] + REST_TOL


def _tops(scene: SceneConfig) -> list[_Top]:
    tops = [_Top("floor", 0.0, None, (math.inf, math.inf))] if scene.floor else []
    for o in scene.obstacles:
        if o.support:
            top = float(_corners(o.size, o.pose)[:, 2].max())
            tops.append(_Top(o.name, top, o.pose, (0.5 * o.size[0], 0.5 * o.size[1])))
    return tops


def _rest_reasons(scene: SceneConfig, obj: ObjectConfig, which: Which) -> list[str]:
    pose = _pose(obj, which)
    bottom = float(_corners(obj.size, pose)[:, 2].min())
    centre = np.asarray(pose.pos)
    under = [t for t in _tops(scene) if t.over(centre)]
    if any(abs(bottom - t.z) <= REST_TOL for t in under):
        return []
    below = [t for t in under if t.z <= bottom + REST_TOL]
    if below:
        t = max(below, key=lambda t: t.z)
        detail = f"its lowest corner is {bottom - t.z:.3f} m above {_support_name(t)} (top z {t.z:.3f})"
    else:
        detail = f"its centre is over no support at or below its lowest corner (z {bottom:.3f})"
    return [f"object {obj.id!r} {which} {_at(pose)}: not resting on a support: {detail}"]


def _support_name(top: _Top) -> str:
    return "the floor" if top.pose is None else f"support {top.name!r}"


def _held_reasons(scene: SceneConfig) -> list[str]:
    out = []
    for obj in scene.objects:
        if obj.held_by is None or obj.grasp is None:
            continue
        holder = scene.robot(obj.held_by)
        expected = ee_world(holder, holder.start_q) @ pose_matrix(obj.grasp)
        dp, dr = pose_error(expected, pose_matrix(obj.start))
        if dp > HOLD_TOL[0] or dr > HOLD_TOL[1]:
            out.append(
                f"object {obj.id!r} start {_at(obj.start)} is held by {holder.id!r} but lies {dp * 1e3:.1f} mm, "
                f"{math.degrees(dr):.1f}° from where its grasp puts it at {holder.id!r}'s start joints"
            )
    return out


@dataclass
class _Reach:
    """Which robots reach a pose, and for the others why not (for the reason text)."""

    robots: list[str]
    out_of_reach: list[str]
    colliding: dict[str, set[str]]
    no_grasp: list[str]
    no_approach: list[str]

    def summary(self) -> str:
        parts = []
        if self.no_grasp:
            parts.append(
                f"no side of the top face fits the gripper (at most {MAX_GRASP_WIDTH * 1e3:.0f} mm) "
                f"for {', '.join(self.no_grasp)}"
            )
        if self.out_of_reach:
            parts.append(f"no IK solution for {', '.join(self.out_of_reach)}")
        if self.no_approach:
            parts.append(f"no collision-free approach above a free grasp for {', '.join(self.no_approach)}")
        for rid, hits in self.colliding.items():
            parts.append(f"{rid}: every IK solution collides, e.g. with {', '.join(sorted(hits)[:3])}")
        return "; ".join(parts) or "no robot tried"


class _World:
    """One compiled scene and one MjData, with the geom bookkeeping the checks need."""

    def __init__(self, scene: SceneConfig, model: mujoco.MjModel | None) -> None:
        self.scene = scene
        self.model = model if model is not None else build(scene, visual=False)
        self.data = initial_data(self.model, scene)
        self.qpos_start = self.data.qpos.copy()
        m = self.model
        self.arm_qpos = {r.id: np.array([m.jnt_qposadr[m.joint(j).id] for j in arm_joints(r.id)]) for r in scene.robots}
        self.obj_qpos = {o.id: int(m.jnt_qposadr[m.joint(object_joint(o.id)).id]) for o in scene.objects}
        self.label = [self._label(g) for g in range(m.ngeom)]
        robot_index = {r.id: i for i, r in enumerate(scene.robots)}
        self.robot_of = np.array([robot_index.get(_robot_id(lab), -1) for lab in self.label])
        self.tool = np.zeros(m.ngeom, dtype=bool)
        for r in scene.robots:
            wrist3 = m.body(f"{r.id}/wrist_3_link").id
            for g in range(m.ngeom):
                if _descends(m, int(m.geom_bodyid[g]), wrist3):
                    self.tool[g] = True
        self.supports = {f"obstacle {o.name!r}" for o in scene.obstacles if o.support} | {"the floor"}

    def _label(self, g: int) -> str:
        m = self.model
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g])) or ""
        if name == "floor":
            return "the floor"
        for prefix, kind in (("obstacle/", "obstacle"), ("wall/", "workspace wall"), ("object/", "object")):
            if name.startswith(prefix):
                return f"{kind} {name.removeprefix(prefix)!r}"
        for r in self.scene.robots:
            if body.startswith(f"{r.id}/"):
                return f"robot {r.id!r}"
        return f"geom {g}"

    # -- state ------------------------------------------------------------------------------------

    def _set(self, robots: Literal["start", "home"], boxes: Which) -> None:
        d = self.data
        d.qpos[:] = self.qpos_start
        if robots == "home":
            for r in self.scene.robots:
                d.qpos[self.arm_qpos[r.id]] = r.home
        if boxes == "goal":
            for o in self.scene.objects:
                self._put(o, o.goal)

    def _put(self, obj: ObjectConfig, pose: Pose) -> None:
        a = self.obj_qpos[obj.id]
        self.data.qpos[a : a + 7] = (*pose.pos, *pose.quat)

    def _collide(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        n = self.data.ncon
        c = self.data.contact
        return np.array(c.geom1[:n]), np.array(c.geom2[:n]), np.array(c.dist[:n])

    # -- checks -----------------------------------------------------------------------------------

    def contact_reasons(self, which: Which) -> list[str]:
        """Reasons for forbidden contacts with robots at start (``start``) or home (``goal``)."""
        self._set("start" if which == "start" else "home", which)
        g1, g2, dist = self._collide()
        held = {(o.held_by, f"object {o.id!r}") for o in self.scene.objects if o.held_by is not None}
        held_boxes = {box for _, box in held} if which == "start" else set()
        worst: dict[tuple[str, str, str], float] = {}
        for a, b, d in zip(g1, g2, dist, strict=True):
            if self.robot_of[b] >= 0 > self.robot_of[a]:
                a, b = b, a
            la, lb = self.label[a], self.label[b]
            if self.robot_of[a] >= 0:
                if which == "start" and self.tool[a] and (_robot_id(la), lb) in held:
                    continue
                kind = "robot"
            elif la.startswith("workspace wall") or lb.startswith("workspace wall"):
                kind = "wall"
                la, lb = (lb, la) if la.startswith("workspace wall") else (la, lb)
                if la in held_boxes:
                    continue
            elif d < -PENETRATION_TOL:
                kind = "penetration"
                la, lb = sorted((la, lb))
            else:
                continue
            key = (kind, la, lb)
            worst[key] = min(worst.get(key, 0.0), float(d))
        state = "at the start" if which == "start" else "at the goals (robots at home)"
        out = []
        for (kind, la, lb), d in worst.items():
            depth = f"{-d * 1e3:.1f} mm"
            if kind == "robot":
                other = "itself" if la == lb else lb
                out.append(f"{la} collides with {other} {state} (penetration {depth})")
            elif kind == "wall":
                out.append(f"{la} lies outside the workspace {state}: it touches the {lb}")
            elif lb in self.supports or la in self.supports:
                box, support = (la, lb) if lb in self.supports else (lb, la)
                out.append(f"{box} sinks {depth} into its support {support} {state}")
            else:
                out.append(f"{la} and {lb} interpenetrate by {depth} {state}")
        return out

    def reach(self, obj: ObjectConfig, which: Which, first_only: bool) -> _Reach:
        """Robots with a collision-free top-down grasp of ``obj`` at its start or goal."""
        pose = _pose(obj, which)
        result = _Reach([], [], {}, [], [])
        self._set("start", "start")
        self._put(obj, pose)
        box = f"object {obj.id!r}"
        margins = self.model.geom_margin.copy()
        self.model.geom_margin[:] = REACH_CLEARANCE
        try:
            self._reach_robots(obj, pose, result, box, first_only)
        finally:
            self.model.geom_margin[:] = margins
            self._set("start", "start")
        return result

    def _reach_robots(self, obj: ObjectConfig, pose: Pose, result: _Reach, box: str, first_only: bool) -> None:
        """Fill ``result`` with the robots that reach ``obj`` at ``pose`` (it is put there already)."""
        target = np.asarray(pose.pos)
        grasps: dict[str, list[np.ndarray]] = {}
        for robot in sorted(self.scene.robots, key=lambda r: _shoulder_distance(r, target)):
            if _shoulder_distance(robot, target) > MAX_REACH:
                result.out_of_reach.append(robot.id)
                continue
            if robot.end_effector not in grasps:
                grasps[robot.end_effector] = grasp_poses(obj.size, pose, robot.end_effector)
            if not grasps[robot.end_effector]:
                result.no_grasp.append(robot.id)
                continue
            hits = self._try(robot, grasps[robot.end_effector], box)
            if hits is None:
                result.out_of_reach.append(robot.id)
            elif hits == {_NO_APPROACH}:
                result.no_approach.append(robot.id)
            elif hits:
                result.colliding[robot.id] = hits - {_NO_APPROACH}
            else:
                result.robots.append(robot.id)
                if first_only:
                    break

    def _try(self, robot: RobotConfig, grasps: list[np.ndarray], box: str) -> set[str] | None:
        """``set()`` when some grasp has a candidate the planner would use, what the IK solutions hit
        otherwise (:data:`_NO_APPROACH` for a free one without a free approach), None without IK.

        As the planner does, candidates (:func:`grasp_candidates`) are found against the scene without the
        other robots (they move), and one of them must then be free with the other robots at their start
        (where idle robots wait). Contacts between the robot's tool (the wrist-3 subtree) and the grasped
        ``box`` do not count at the grasp; at the approach nothing may be touched.
        """
        adr = self.arm_qpos[robot.id]
        me = self.scene.robots.index(robot)
        hits: set[str] = set()
        solved = False
        free_grasp = False

        def free(q: np.ndarray, excused: str | None, alone: bool) -> bool:
            nonlocal solved
            solved = True
            self.data.qpos[adr] = q
            found = self._robot_hits(me, excused, alone)
            hits.update(found)
            return not found

        def at(q: np.ndarray) -> bool:
            nonlocal free_grasp
            ok = free(q, box, True)
            free_grasp = free_grasp or ok
            return ok

        try:
            for T in grasps:
                for c in grasp_candidates(robot, T, at, lambda q: free(q, None, True)):
                    if free(c.q_at, box, False) and free(c.q_above, None, False):
                        return set()
            if free_grasp and not hits:
                hits.add(_NO_APPROACH)
        finally:
            self.data.qpos[adr] = self.qpos_start[adr]
        return hits if solved else None

    def pick_and_place(self, obj: ObjectConfig, spheres: SphereCheck) -> list[str]:
        """Ids of the robots that pass :func:`pick_and_place_robots`'s criterion for ``obj``."""
        out = []
        margins = self.model.geom_margin.copy()
        self.model.geom_margin[:] = REACH_CLEARANCE
        self._set("start", "start")
        try:
            for me, robot in enumerate(self.scene.robots):
                far = max(_shoulder_distance(robot, np.asarray(p.pos)) for p in (obj.start, obj.goal))
                if obj.held_by is None and far <= MAX_REACH and self._picks_and_places(me, obj, spheres):
                    out.append(robot.id)
        finally:
            self.model.geom_margin[:] = margins
            self._set("start", "start")
        return out

    def _picks_and_places(self, me: int, obj: ObjectConfig, spheres: SphereCheck) -> bool:
        robot = self.scene.robots[me]
        adr = self.arm_qpos[robot.id]
        k = self.scene.objects.index(obj)
        box = f"object {obj.id!r}"

        def free(q: np.ndarray, excused: str | None) -> bool:
            self.data.qpos[adr] = q
            return not self._robot_hits(me, excused, alone=True)

        def above(q: np.ndarray) -> bool:
            return spheres.free(me, q, k) and free(q, None)

        for T in grasp_poses(obj.size, obj.start, robot.end_effector):
            for cand in grasp_candidates(robot, T, lambda q: free(q, box), above):
                rel = grasp_in_ee(cand, obj.start)
                if not spheres.free(me, cand.q_above, k, rel):
                    continue
                places = place_candidates(robot, obj.goal, rel, *self._holding_tests(me, obj, rel, spheres))
                self._put(obj, obj.start)
                if places:
                    return True
        return False

    def _holding_tests(
        self, me: int, obj: ObjectConfig, rel: np.ndarray, spheres: SphereCheck
    ) -> tuple[Callable[[np.ndarray], bool], Callable[[np.ndarray], bool]]:
        """The tests of a place configuration and of its approach for robot ``me`` holding ``obj`` at ``rel``."""
        k = self.scene.objects.index(obj)

        def at(q: np.ndarray) -> bool:
            return self._holding_free(me, obj, q, rel, at_place=True)

        def above(q: np.ndarray) -> bool:
            return spheres.free(me, q, k, rel) and self._holding_free(me, obj, q, rel, at_place=False)

        return at, above

    def _holding_free(self, me: int, obj: ObjectConfig, q: np.ndarray, rel: np.ndarray, at_place: bool) -> bool:
        """Whether robot ``me`` at ``q`` holding ``obj`` at ``rel`` keeps :data:`REACH_CLEARANCE` from all it
        must not touch, other robots aside: its tool may touch the box, and ``at_place`` the box its support."""
        robot = self.scene.robots[me]
        self.data.qpos[self.arm_qpos[robot.id]] = q
        pos, quat = matrix_to_pose(ee_world(robot, q) @ rel)
        self._put(obj, Pose(pos=tuple(float(v) for v in pos), quat=tuple(float(v) for v in quat)))  # type: ignore[arg-type]
        g1, g2, dist = self._collide()
        box = f"object {obj.id!r}"
        for a, b, d in zip(g1, g2, dist, strict=True):
            if d >= REACH_CLEARANCE:
                continue
            la, lb = self.label[a], self.label[b]
            if la.startswith("workspace wall") or lb.startswith("workspace wall"):
                continue
            if box not in (la, lb) and me not in (self.robot_of[a], self.robot_of[b]):
                continue
            if any(self.robot_of[g] >= 0 and self.robot_of[g] != me for g in (a, b)):
                continue
            if box in (la, lb) and la != lb:
                other = b if la == box else a
                if self.robot_of[other] == me and self.tool[other]:
                    continue
                if at_place and (self.label[other] == "the floor" or self.label[other].startswith("obstacle ")):
                    continue
            return False
        return True

    def _robot_hits(self, me: int, box: str | None, alone: bool = False) -> set[str]:
        """What robot ``me`` comes closer than :data:`REACH_CLEARANCE` to in the current configuration, tool
        contacts with ``box`` aside, other robots aside when ``alone`` (the model's margins must be at least
        that clearance)."""
        g1, g2, dist = self._collide()
        mine_1, mine_2 = self.robot_of[g1] == me, self.robot_of[g2] == me
        involved = (mine_1 | mine_2) & (dist < REACH_CLEARANCE)
        if alone:
            others = np.where(mine_1, self.robot_of[g2], self.robot_of[g1])
            involved &= (others < 0) | (others == me)
        found: set[str] = set()
        for a, b, first in zip(g1[involved], g2[involved], mine_1[involved], strict=True):
            own, other = (a, b) if first else (b, a)
            if self.tool[own] and self.label[other] == box:
                continue
            found.add("itself" if self.robot_of[other] == me else self.label[other])
        return found


_NO_APPROACH = "no approach"
"""What :meth:`_World._try` records for a collision-free grasp without a collision-free approach."""


def _robot_id(label: str) -> str:
    return label[len("robot '") : -1] if label.startswith("robot '") else ""


def _descends(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False


def _shoulder_distance(robot: RobotConfig, point: np.ndarray) -> float:
    T = pose_matrix(robot.base)
    shoulder = T[:3, 3] + T[:3, 2] * SHOULDER_HEIGHT
    return float(np.linalg.norm(point - shoulder))
