"""Execute a trajectory in MuJoCo: arms played back kinematically, grasps as weld constraints.

Arms — kinematic playback. Before every physics step each arm's joint positions are set to the trajectory
(linearly interpolated between grid points, a grid step lasting ``scene.time_step_s``) and its joint
velocities to the grid velocity of that segment; the arm actuators are switched off (zero gain and bias).
Why not position control through the Menagerie servos: they track with a lag that depends on the load and
the speed, so the executed motion would differ from the planned, validated one, and the re-planning state
(the joint angles at the dropping step) would not be the trajectory's. Playback reproduces the plan exactly;
the arms still act on the objects through contacts and welds, and the set joint velocities make the
held objects (and a released one) move with the arm.

Grasps — one weld equality per (robot, object) pair between the robot's ``tool`` body, which carries the
``ee`` site at a fixed offset, and the object's body, inactive in the model. At the first step at which
``trajectory.held`` shows a robot holding an object the weld is switched on with the relative pose the two
bodies have at that moment (``eq_data[3:6]`` position and ``eq_data[6:10]`` quaternion of the object in
the tool frame, anchor ``eq_data[0:3]`` = 0 at the object's origin, ``eq_data[11]`` = 0 so that
``mj_setConst`` leaves it alone; the MuJoCo 4.0.1 layout), and off at the first step it is not held.
The gripper's fingers stay open: the weld is the grasp.

Objects are fully physical, with one exception: a held object does not touch the invisible walls (the
planner carries boxes outside them, it ignores them); a released object touches them again once it lies
wholly inside the workspace, so the walls keep it within reach and never catch it half-way through.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from retamp.errors import InvalidInputError
from schemas import SceneConfig
from schemas.trajectory import NOT_HELD, Trajectory
from services.scenes.builder import (
    OBJECT_BITS,
    TIMESTEP,
    arm_actuators,
    arm_joints,
    build_spec,
    ee_site,
    initial_data,
    object_geom,
    object_joint,
)

Array = NDArray[np.float64]

WELD_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
"""Weld impedance: near-rigid, so a held box stays within ~0.1 mm of where the plan puts it."""
HELD_BITS = (OBJECT_BITS[0] & ~2, OBJECT_BITS[1] & ~2)
"""contype/conaffinity of a held object: the object bits without the wall bit (2)."""


def weld_name(robot_id: str, object_id: str) -> str:
    return f"grasp/{robot_id}/{object_id}"


def tool_body(robot_id: str) -> str:
    return f"{robot_id}/tool"


def build_sim_model(scene: SceneConfig) -> mujoco.MjModel:
    """The scene (no visuals) with one inactive weld per (robot, object) pair and the arm servos off.

    The physics timestep is the builder's 2 ms, shortened where needed so that a grid step is a whole
    number of physics steps; the welds' time constant is two timesteps, the stiffest MuJoCo allows.
    """
    substeps = max(1, math.ceil(scene.time_step_s / TIMESTEP - 1e-9))
    timestep = scene.time_step_s / substeps
    spec = build_spec(scene, visual=False)
    spec.option.timestep = timestep
    for robot in scene.robots:
        for obj in scene.objects:
            spec.add_equality(
                name=weld_name(robot.id, obj.id),
                type=mujoco.mjtEq.mjEQ_WELD,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                name1=tool_body(robot.id),
                name2=object_geom(obj.id),
                active=False,
                solref=[2 * timestep, 1.0],
                solimp=list(WELD_SOLIMP),
                data=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            )
    model = spec.compile()
    for robot in scene.robots:
        for name in arm_actuators(robot.id):
            i = model.actuator(name).id
            model.actuator_gainprm[i] = 0.0
            model.actuator_biasprm[i] = 0.0
    return model


@dataclass(frozen=True)
class SimIndex:
    """Where each robot's and object's state lives in the model."""

    arm_qpos: NDArray[np.int64]  # (R, 6)
    arm_dof: NDArray[np.int64]  # (R, 6)
    obj_qpos: NDArray[np.int64]  # (O,) first qpos address of each free joint
    obj_dof: NDArray[np.int64]  # (O, 6) dof addresses of each free joint
    obj_body: NDArray[np.int64]  # (O,)
    obj_geom: NDArray[np.int64]  # (O,)
    obj_half: Array  # (O, 3) half sizes
    tool: NDArray[np.int64]  # (R,) tool body ids
    ee: NDArray[np.int64]  # (R,) ee site ids
    weld: NDArray[np.int64]  # (R, O) equality ids

    @staticmethod
    def of(model: mujoco.MjModel, scene: SceneConfig) -> SimIndex:
        def joint(name: str) -> int:
            return int(model.joint(name).id)

        free = [joint(object_joint(o.id)) for o in scene.objects]
        return SimIndex(
            arm_qpos=np.array([[model.jnt_qposadr[joint(j)] for j in arm_joints(r.id)] for r in scene.robots]),
            arm_dof=np.array([[model.jnt_dofadr[joint(j)] for j in arm_joints(r.id)] for r in scene.robots]),
            obj_qpos=np.array([model.jnt_qposadr[j] for j in free], dtype=np.int64),
            obj_dof=np.array([model.jnt_dofadr[j] + np.arange(6) for j in free], dtype=np.int64).reshape(-1, 6),
            obj_body=np.array([model.body(object_geom(o.id)).id for o in scene.objects], dtype=np.int64),
            obj_geom=np.array([model.geom(object_geom(o.id)).id for o in scene.objects], dtype=np.int64),
            obj_half=np.array([[s / 2 for s in o.size] for o in scene.objects], dtype=np.float64).reshape(-1, 3),
            tool=np.array([model.body(tool_body(r.id)).id for r in scene.robots], dtype=np.int64),
            ee=np.array([model.site(ee_site(r.id)).id for r in scene.robots], dtype=np.int64),
            weld=np.array(
                [[model.equality(weld_name(r.id, o.id)).id for o in scene.objects] for r in scene.robots],
                dtype=np.int64,
            ).reshape(len(scene.robots), len(scene.objects)),
        )


class Executor:
    """A trajectory being executed in MuJoCo, at grid step :attr:`step` (see the module docstring).

    ``model`` may be one :func:`build_sim_model` made for this scene; the executor changes it (weld poses,
    object contact bits), so give each executor its own (:meth:`fork` copies it).
    """

    def __init__(self, scene: SceneConfig, trajectory: Trajectory, model: mujoco.MjModel | None = None) -> None:
        if trajectory.robot_ids != tuple(r.id for r in scene.robots) or trajectory.object_ids != tuple(
            o.id for o in scene.objects
        ):
            raise InvalidInputError("the trajectory's robot and object ids are not the scene's, in the same order")
        self.scene = scene
        self.trajectory = trajectory
        self.model = model if model is not None else build_sim_model(scene)
        self.index = SimIndex.of(self.model, scene)
        self.substeps = max(1, round(scene.time_step_s / self.model.opt.timestep))
        self.data = initial_data(self.model, scene)
        self.step = 0
        self.holding = np.full(len(scene.robots), NOT_HELD, dtype=np.int64)
        """Object welded to each robot now, or -1."""
        self.walls_off = np.zeros(len(scene.objects), dtype=bool)
        """Objects that do not touch the walls now (held, or released outside the workspace)."""
        self.outside = np.zeros(len(scene.objects), dtype=bool)
        """Released objects not yet wholly inside the workspace (they do not touch the walls)."""
        self._set_arms(trajectory.q[0], np.zeros_like(trajectory.q[0]), kinematics=True)
        self._switch_welds(trajectory.held[0])

    # -- playback ------------------------------------------------------------------------------------
    def run_to(self, step: int) -> None:
        """Play the trajectory from the current grid step to ``step`` (physics all the way)."""
        if not self.step <= step < self.trajectory.steps:
            raise InvalidInputError(
                f"cannot run from step {self.step} to step {step}; steps run forward, up to {self.trajectory.steps - 1}"
            )
        q, n = self.trajectory.q, self.substeps
        for t in range(self.step, step):
            dq = q[t + 1] - q[t]
            v = dq / self.scene.time_step_s
            for j in range(n):
                self._set_arms(q[t] + (j / n) * dq, v)
                mujoco.mj_step(self.model, self.data)
                self._catch_in_walls()
            self._set_arms(q[t + 1], v, kinematics=True)
            self.step = t + 1
            self._switch_welds(self.trajectory.held[t + 1])

    def hold_still(self, physics_steps: int = 1) -> None:
        """Simulate with every robot standing still at the current grid step's joints."""
        q = self.trajectory.q[self.step]
        still = np.zeros_like(q)
        for _ in range(physics_steps):
            self._set_arms(q, still)
            mujoco.mj_step(self.model, self.data)
            self._catch_in_walls()
        self._set_arms(q, still, kinematics=True)

    def settle(self, linear_tol: float, angular_tol: float, window_s: float, timeout_s: float) -> tuple[float, bool]:
        """Hold the robots still until every object has stayed below both speed thresholds for ``window_s``.

        Returns the simulated time (s) until the objects came to rest (the start of that quiet window) and
        False, or ``timeout_s`` and True when they had not come to rest by then.
        """
        dt = float(self.model.opt.timestep)
        window, limit = max(1, math.ceil(window_s / dt - 1e-9)), math.ceil(timeout_s / dt - 1e-9)
        q = self.trajectory.q[self.step]
        still = np.zeros_like(q)
        quiet = 0
        for i in range(limit):
            self._set_arms(q, still)
            mujoco.mj_step(self.model, self.data)
            self._catch_in_walls()
            lin, ang = self.object_speeds()
            quiet = quiet + 1 if bool((lin < linear_tol).all() and (ang < angular_tol).all()) else 0
            if quiet >= window or not self.finite():
                self._set_arms(q, still, kinematics=True)
                return (i + 1 - quiet) * dt, quiet < window
        self._set_arms(q, still, kinematics=True)
        return timeout_s, True

    def release(self, robot: int) -> int:
        """Switch off robot ``robot``'s weld; the object it held, which is now free."""
        k = int(self.holding[robot])
        if k == NOT_HELD:
            raise InvalidInputError(f"robot {self.scene.robots[robot].id!r} holds nothing at step {self.step}")
        self.data.eq_active[self.index.weld[robot, k]] = 0
        self.holding[robot] = NOT_HELD
        if k not in self.holding:
            self.outside[k] = True
            self._catch_in_walls()
        return k

    def fork(self) -> Executor:
        """An independent copy at the same state (own model and data)."""
        other = copy.copy(self)
        other.model = copy.copy(self.model)
        other.data = copy.copy(self.data)
        other.holding = self.holding.copy()
        other.walls_off = self.walls_off.copy()
        other.outside = self.outside.copy()
        return other

    # -- state ----------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def object_pose(self, k: int) -> tuple[Array, Array]:
        """World position and quaternion (w, x, y, z) of object ``k``."""
        a = int(self.index.obj_qpos[k])
        return self.data.qpos[a : a + 3].copy(), self.data.qpos[a + 3 : a + 7].copy()

    def object_speeds(self) -> tuple[Array, Array]:
        """(O,) linear (m/s) and angular (rad/s) speeds of the objects."""
        v = self.data.qvel[self.index.obj_dof]
        return np.linalg.norm(v[:, :3], axis=1), np.linalg.norm(v[:, 3:], axis=1)

    def set_object_velocity(self, k: int, linear: Array, angular: Array) -> None:
        """Set object ``k``'s velocity: ``linear`` of its origin and ``angular``, both in the world frame.

        MuJoCo's free joint takes the linear part in the world frame and the angular part in the body frame.
        """
        _, quat = self.object_pose(k)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, quat)
        dof = self.index.obj_dof[k]
        self.data.qvel[dof[:3]] = linear
        self.data.qvel[dof[3:]] = R.reshape(3, 3).T @ np.asarray(angular, dtype=np.float64)

    def ee_site_pose(self, robot: int) -> Array:
        """4×4 world pose of robot ``robot``'s ``ee`` site as MuJoCo has it."""
        T = np.eye(4)
        i = int(self.index.ee[robot])
        T[:3, :3] = self.data.site_xmat[i].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[i]
        return T

    def warnings(self) -> list[str]:
        """MuJoCo warnings raised so far, with their counts."""
        return [f"{mujoco.mjtWarning(i).name} x{w.number}" for i, w in enumerate(self.data.warning) if w.number > 0]

    def finite(self) -> bool:
        return bool(np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all())

    # -- internals ------------------------------------------------------------------------------------
    def _set_arms(self, q: Array, v: Array, kinematics: bool = False) -> None:
        """Set the arms' joints; ``kinematics``: also recompute the frames (``mj_step`` does it itself)."""
        self.data.qpos[self.index.arm_qpos] = q
        self.data.qvel[self.index.arm_dof] = v
        if kinematics:
            mujoco.mj_kinematics(self.model, self.data)

    def _switch_welds(self, held: NDArray[np.int64]) -> None:
        for r, k in enumerate(held):
            k = int(k)
            if k == self.holding[r]:
                continue
            if self.holding[r] != NOT_HELD:
                self.release(r)
            if k != NOT_HELD:
                self._weld(r, k)

    def _weld(self, r: int, k: int) -> None:
        """Weld object k to robot r's tool at their current relative pose."""
        d, idx = self.data, self.index
        tool, body = int(idx.tool[r]), int(idx.obj_body[k])
        inv_pos, inv_quat = np.empty(3), np.empty(4)
        mujoco.mju_negPose(inv_pos, inv_quat, d.xpos[tool], d.xquat[tool])
        rel_pos, rel_quat = np.empty(3), np.empty(4)
        mujoco.mju_mulPose(rel_pos, rel_quat, inv_pos, inv_quat, d.xpos[body], d.xquat[body])
        e = int(idx.weld[r, k])
        eq = self.model.eq_data[e]
        eq[0:3] = 0.0
        eq[3:6] = rel_pos
        eq[6:10] = rel_quat
        eq[10] = 1.0
        eq[11] = 0.0
        d.eq_active[e] = 1
        self.holding[r] = k
        self.outside[k] = False
        self._walls(k, on=False)

    def _walls(self, k: int, on: bool) -> None:
        """Let object k touch the walls or not (its geom's and body's contact bits, kept equal)."""
        contype, conaffinity = OBJECT_BITS if on else HELD_BITS
        g, b = int(self.index.obj_geom[k]), int(self.index.obj_body[k])
        self.model.geom_contype[g] = self.model.body_contype[b] = contype
        self.model.geom_conaffinity[g] = self.model.body_conaffinity[b] = conaffinity
        self.walls_off[k] = not on

    def _catch_in_walls(self) -> None:
        """Released objects that lie wholly inside the workspace touch the walls again."""
        if not self.outside.any():
            return
        lo, hi = np.asarray(self.scene.workspace.lo), np.asarray(self.scene.workspace.hi)
        for k in np.flatnonzero(self.outside):
            body = self.index.obj_body[k]
            corners = _box_corners(self.data.xpos[body], self.data.xmat[body], self.index.obj_half[k])
            if (corners >= lo).all() and (corners <= hi).all():
                self.outside[k] = False
                self._walls(int(k), on=True)


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)


def _box_corners(pos: Array, mat: Array, half: Array) -> Array:
    return np.asarray(pos) + (_SIGNS * half) @ np.asarray(mat).reshape(3, 3).T
