"""Replay a trajectory against MuJoCo's exact geometry: the final word on whether a plan is a success.

Checked at every grid step and at ``substeps`` points inside each step (joints interpolated linearly, held
objects carried rigidly by their holder's end-effector): no penetration except the grasp itself (a tool
touching the object it holds, or is about to grasp or has just released) and a box resting on or being set
down on a support; joint limits; the per-step velocity limit; every object at its goal and every robot home
at the end. Invisible walls (they only keep dropped objects within reach) are ignored.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from schemas import SceneConfig
from schemas.trajectory import NOT_HELD, Trajectory
from services.kinematics.transforms import pose_to_matrix, quat_to_matrix, rigid_inverse
from services.planning.mj_state import ARM_JOINTS, ModelIndex, model_index, set_carried
from services.scenes.builder import build

PENETRATION_TOL = 1e-3
"""Contacts deeper than this (m) are collisions; shallower ones are numerical touching."""
GOAL_POSITION_TOL = 0.01
GOAL_ANGLE_TOL = 0.05
HOME_TOL = 1e-6
VELOCITY_TOL = 1e-9
MAX_REASONS = 10


@dataclass
class ValidationReport:
    ok: bool = True
    reasons: list[str] = field(default_factory=list)
    states_checked: int = 0

    def fail(self, reason: str) -> None:
        self.ok = False
        if len(self.reasons) < MAX_REASONS:
            self.reasons.append(reason)


def _angle(qa: np.ndarray, qb: np.ndarray) -> float:
    return float(2.0 * np.arccos(min(1.0, abs(float(np.dot(qa, qb))))))


def validate(
    scene: SceneConfig, traj: Trajectory, substeps: int = 4, model: mujoco.MjModel | None = None
) -> ValidationReport:
    """Check a trajectory against the scene's exact MuJoCo geometry and the plan's limits."""
    report = ValidationReport()
    model = model if model is not None else build(scene, visual=False)
    data = mujoco.MjData(model)
    idx = model_index(model, scene)
    saved = model.geom_contype.copy(), model.geom_conaffinity.copy()
    _skip_still_pairs(model, idx)
    try:
        _check_states(scene, traj, model, data, idx, substeps, report)
    finally:
        model.geom_contype[:], model.geom_conaffinity[:] = saved
    return report


def _skip_still_pairs(model: mujoco.MjModel, idx: ModelIndex) -> None:
    """Let MuJoCo skip pairs whose contacts the replay ignores: walls (never checked) and pairs of two geoms
    that never move (floor, obstacles). Only with symmetric bitmasks, where a pair collides iff its contypes
    share a bit: clearing a still geom's contype keeps its pairs with robots and objects."""
    if not np.array_equal(model.geom_contype, model.geom_conaffinity):
        return
    still = (idx.geom_robot < 0) & (idx.geom_object < 0)
    model.geom_contype[still] = 0
    model.geom_conaffinity[idx.geom_wall] = 0
    model.geom_contype[idx.geom_wall] = 0


def _check_states(
    scene: SceneConfig, traj: Trajectory, model: mujoco.MjModel, data: mujoco.MjData, idx: ModelIndex, substeps: int,
    report: ValidationReport,
) -> None:
    _check_limits(scene, traj, model, idx, report)
    _check_end(scene, traj, report)
    # the pose of each held object relative to its holder's EE, per grid step
    mounts = list(scene.robots)
    T = traj.steps
    # whether each object's recorded pose changes from step t to t + 1 (np.allclose, for all steps at once)
    moved = np.zeros((T, traj.objects.shape[1]), dtype=bool)
    moved[:-1] = ~np.isclose(traj.objects[1:], traj.objects[:-1]).all(axis=2)
    joints = np.concatenate(idx.robot_qpos)  # qpos addresses of every robot's joints, robot by robot
    for t in range(T):
        nxt = min(t + 1, T - 1)
        fracs = [0.0] if t == T - 1 else [k / substeps for k in range(substeps)]
        grasps: dict[tuple[int, int], np.ndarray] = {}
        for r in range(len(mounts)):
            k = int(traj.held[t, r])
            if k != NOT_HELD:
                T_ee = pose_to_matrix(traj.ee[t, r, :3], traj.ee[t, r, 3:])
                T_obj = pose_to_matrix(traj.objects[t, k, :3], traj.objects[t, k, 3:])
                grasps[(r, k)] = rigid_inverse(T_ee) @ T_obj
        for f in fracs:
            q = (1.0 - f) * traj.q[t] + f * traj.q[nxt]
            _set_state(model, data, idx, q, traj, t, nxt, f, grasps, moved[t], joints)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            report.states_checked += 1
            _check_contacts(model, data, idx, traj, t, report, time=t + f)
            if not report.ok and len(report.reasons) >= MAX_REASONS:
                return


def _set_state(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    idx: ModelIndex,
    q: np.ndarray,
    traj: Trajectory,
    t: int,
    nxt: int,
    f: float,
    grasps: dict[tuple[int, int], np.ndarray],
    moved: np.ndarray,
    joints: np.ndarray,
) -> None:
    """Robots at ``q``; a held object carried rigidly by its holder's EE site (placed by a first
    ``mj_kinematics``), every other object at its recorded pose."""
    data.qpos[joints] = q.ravel()
    held_now = {k: r for (r, k) in grasps}
    for k, adr in enumerate(idx.object_qpos):
        if k not in held_now:
            data.qpos[adr : adr + 7] = traj.objects[nxt if f > 0.0 and moved[k] else t, k]
    if held_now:
        mujoco.mj_kinematics(model, data)
        for k, holder in held_now.items():
            set_carried(data, idx.object_qpos[k], idx.ee_site[holder], grasps[(holder, k)])
    data.qvel[:] = 0.0


def _near_grasp(traj: Trajectory, r: int, k: int, t: int) -> bool:
    lo, hi = max(0, t - 1), min(traj.steps, t + 2)
    return bool((traj.held[lo:hi, r] == k).any())


def _check_contacts(
    model: mujoco.MjModel, data: mujoco.MjData, idx: ModelIndex, traj: Trajectory, t: int, report: ValidationReport,
    time: float,
) -> None:
    n = data.ncon
    if n == 0:
        return
    dists = data.contact.dist[:n].tolist()
    if min(dists) >= -PENETRATION_TOL:
        return
    geoms = data.contact.geom[:n].tolist()
    for (g1, g2), depth in zip(geoms, dists, strict=True):
        if depth >= -PENETRATION_TOL:
            continue
        if idx.geom_wall[g1] or idx.geom_wall[g2]:
            continue
        if _allowed(idx, traj, t, g1, g2) or _allowed(idx, traj, t, g2, g1):
            continue
        n1, n2 = model.geom(g1).name or f"geom {g1}", model.geom(g2).name or f"geom {g2}"
        b1, b2 = model.body(int(model.geom_bodyid[g1])).name, model.body(int(model.geom_bodyid[g2])).name
        report.fail(f"step {time:.2f}: {b1}:{n1} penetrates {b2}:{n2} by {-depth * 1000:.1f} mm")


def _allowed(idx: ModelIndex, traj: Trajectory, t: int, a: int, b: int) -> bool:
    """A tool touching its (about to be) held object; a free or held box touching a support."""
    k = int(idx.geom_object[b])
    if k < 0:
        return False
    r = int(idx.geom_robot[a])
    if r >= 0 and idx.geom_tool[a] and _near_grasp(traj, r, k, t):
        return True
    return bool(idx.geom_support[a] and (traj.held[max(0, t - 1) : t + 2, :] == k).any())


def _check_limits(
    scene: SceneConfig, traj: Trajectory, model: mujoco.MjModel, idx: ModelIndex, report: ValidationReport
) -> None:
    vmax = np.array([r.vmax for r in scene.robots])
    step = np.abs(np.diff(traj.q, axis=0))
    over = step > vmax[None] + VELOCITY_TOL
    if over.any():
        t, r, j = (int(x) for x in np.argwhere(over)[0])
        report.fail(
            f"robot {scene.robots[r].id!r} joint {j} moves {step[t, r, j]:.4f} rad at step {t}; "
            f"limit {vmax[r, j]} rad per step"
        )
    for r, robot in enumerate(scene.robots):
        lo = np.array([model.jnt_range[model.joint(f"{robot.id}/{j}_joint").id][0] for j in ARM_JOINTS])
        hi = np.array([model.jnt_range[model.joint(f"{robot.id}/{j}_joint").id][1] for j in ARM_JOINTS])
        bad = (traj.q[:, r] < lo - 1e-9) | (traj.q[:, r] > hi + 1e-9)
        if bad.any():
            t, j = (int(x) for x in np.argwhere(bad)[0])
            report.fail(f"robot {robot.id!r} joint {j} leaves its range at step {t}: {traj.q[t, r, j]:.4f} rad")


def _check_end(scene: SceneConfig, traj: Trajectory, report: ValidationReport) -> None:
    for r, robot in enumerate(scene.robots):
        gap = float(np.max(np.abs(traj.q[-1, r] - np.asarray(robot.home))))
        if gap > HOME_TOL:
            report.fail(f"robot {robot.id!r} ends {gap:.4f} rad away from home")
        if traj.held[-1, r] != NOT_HELD:
            report.fail(f"robot {robot.id!r} still holds an object at the end")
    for k, obj in enumerate(scene.objects):
        pos, quat = traj.objects[-1, k, :3], traj.objects[-1, k, 3:]
        dist = float(np.linalg.norm(pos - np.asarray(obj.goal.pos)))
        up_ok = _angle(quat, np.asarray(obj.goal.quat)) <= GOAL_ANGLE_TOL or _same_up_and_symmetric(quat, obj.goal.quat)
        if dist > GOAL_POSITION_TOL or not up_ok:
            report.fail(f"object {obj.id!r} ends {dist * 100:.1f} cm from its goal")


def _same_up_and_symmetric(qa: np.ndarray, qb: tuple[float, float, float, float]) -> bool:
    """A box turned by a half turn about its vertical axis occupies the same space: that counts as at goal."""
    Ra, Rb = quat_to_matrix(np.asarray(qa)), quat_to_matrix(np.asarray(qb))
    rel = Ra.T @ Rb
    return bool(abs(rel[2, 2] - 1.0) < 1e-3 and abs(abs(rel[0, 0]) - 1.0) < 1e-3)
