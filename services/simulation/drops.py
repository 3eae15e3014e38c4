"""Dropping objects (thesis §3.1.5, Algorithm 1) and the new initial configuration g¹ it leads to.

At a dropping step one held object, chosen at random, is released with the velocity it has on the
end-effector (the EE's linear and angular velocity from the trajectory's central differences, carried to
the object's origin: ``v = v_ee + ω × (p_obj − p_ee)``); every other held object stays welded to its
robot; all robots stand still; the simulation runs until every object has moved slower than
:data:`REST_LINEAR` and :data:`REST_ANGULAR` for :data:`REST_WINDOW_S`, or :data:`SETTLE_TIMEOUT_S` has
passed (recorded in the result, and g¹ is then not a resting state: infeasible).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from retamp.errors import InvalidInputError, RetampError
from schemas import Pose, SceneConfig
from schemas.trajectory import NOT_HELD, Trajectory
from services.scenes.feasibility import check
from services.simulation.executor import Executor
from services.simulation.replan_state import new_configuration

Array = NDArray[np.float64]

REST_LINEAR = 1e-3
"""m/s: an object slower than this (and than :data:`REST_ANGULAR`) is at rest."""
REST_ANGULAR = 1e-2
"""rad/s."""
REST_WINDOW_S = 0.2
"""Every object must stay at rest this long (simulated s)."""
SETTLE_TIMEOUT_S = 10.0
"""Simulated time after the release at which settling gives up."""


class SimulationError(RetampError):
    """The physics diverged: a bug or a broken model, not an outcome to store."""


@dataclass(frozen=True)
class DropResult:
    """One drop: what fell, where it came to rest, and the new initial configuration ``g1``.

    ``feasible`` is False when g¹ fails :func:`services.scenes.feasibility.check`, the objects had not
    come to rest by the timeout, or MuJoCo warned; ``reasons`` says which.
    """

    step: int
    dropped_object: str
    rest_pose: Pose
    settle_time_s: float
    timed_out: bool
    g1: SceneConfig
    feasible: bool
    reasons: list[str]
    holder: str = ""
    """The robot that let go."""
    release_velocity: tuple[float, ...] = ()
    """The dropped object's linear (m/s) and angular (rad/s) velocity at release, world frame."""
    disturbed: list[str] = field(default_factory=list)
    """Placed or untouched objects the drop knocked away; in g¹ they start where they came to rest."""
    warnings: list[str] = field(default_factory=list)
    """MuJoCo warnings during execution or settling (none expected)."""


def choose_drop_steps(trajectory: Trajectory, n: int, rng: np.random.Generator) -> list[int]:
    """``n`` distinct dropping steps (fewer if there are fewer) among those where some robot holds an object, sorted."""
    candidates = trajectory.holding_steps()
    if n < 0:
        raise InvalidInputError(f"the number of drops must be at least 0, got {n}")
    k = min(n, int(candidates.size))
    return sorted(int(s) for s in rng.choice(candidates, size=k, replace=False)) if k else []


def drop(
    scene: SceneConfig,
    trajectory: Trajectory,
    step: int,
    rng: np.random.Generator,
    *,
    timeout_s: float = SETTLE_TIMEOUT_S,
    model: mujoco.MjModel | None = None,
) -> DropResult:
    """Execute ``trajectory`` up to ``step``, drop one held object there and build g¹."""
    executor = Executor(scene, trajectory, model)
    executor.run_to(step)
    return _drop_here(executor, rng, timeout_s)


def drops(
    scene: SceneConfig,
    trajectory: Trajectory,
    steps: Iterable[int],
    rng: np.random.Generator,
    *,
    timeout_s: float = SETTLE_TIMEOUT_S,
) -> list[DropResult]:
    """One drop at each of ``steps`` (in increasing order), executing the trajectory only once.

    The same as calling :func:`drop` for each step in order with the same ``rng``.
    """
    executor = Executor(scene, trajectory)
    results = []
    for step in sorted(steps):
        executor.run_to(step)
        results.append(_drop_here(executor.fork(), rng, timeout_s))
    return results


def ee_velocity(trajectory: Trajectory, step: int, dt: float) -> tuple[Array, Array]:
    """(R, 3) linear and (R, 3) angular world velocities of the EEs at ``step``, central differences
    of ``trajectory.ee`` (one-sided at the ends)."""
    a, b = max(step - 1, 0), min(step + 1, trajectory.steps - 1)
    span = (b - a) * dt
    R = len(trajectory.robot_ids)
    if span == 0.0:
        return np.zeros((R, 3)), np.zeros((R, 3))
    lin = (trajectory.ee[b, :, :3] - trajectory.ee[a, :, :3]) / span
    ang = np.empty((R, 3))
    inv, rel = np.empty(4), np.empty(4)
    for r in range(R):
        mujoco.mju_negQuat(inv, trajectory.ee[a, r, 3:])
        mujoco.mju_mulQuat(rel, trajectory.ee[b, r, 3:], inv)  # world-frame rotation from a to b
        mujoco.mju_quat2Vel(ang[r], rel, span)
    return lin, ang


def _drop_here(executor: Executor, rng: np.random.Generator, timeout_s: float) -> DropResult:
    scene, trajectory, step = executor.scene, executor.trajectory, executor.step
    held = sorted(int(k) for k in executor.holding if k != NOT_HELD)
    if not held:
        raise InvalidInputError(f"no robot holds an object at step {step}; drops happen at trajectory.holding_steps()")
    k = held[int(rng.integers(len(held)))]
    grippers = [int(r) for r in np.flatnonzero(executor.holding == k)]  # two during a handover
    r = grippers[0]
    lin, ang = ee_velocity(trajectory, step, scene.time_step_s)
    p_ee = executor.ee_site_pose(r)[:3, 3]
    for g in grippers:
        executor.release(g)
    p_obj, _ = executor.object_pose(k)
    v = lin[r] + np.cross(ang[r], p_obj - p_ee)
    executor.set_object_velocity(k, v, ang[r])
    for other in executor.holding:
        if other != NOT_HELD:
            executor.set_object_velocity(int(other), np.zeros(3), np.zeros(3))
    settle_time, timed_out = executor.settle(REST_LINEAR, REST_ANGULAR, REST_WINDOW_S, timeout_s)
    oid = scene.objects[k].id
    if not executor.finite():
        raise SimulationError(
            f"the simulation of the drop of {oid!r} at step {step} diverged (NaN in the state); "
            f"MuJoCo warnings: {', '.join(executor.warnings()) or 'none'}"
        )
    poses = [_pose(*executor.object_pose(i)) for i in range(len(scene.objects))]
    holders = _holders(executor)
    new = new_configuration(scene, trajectory, step, poses, holders, oid)
    warnings = executor.warnings()
    reasons = []
    if warnings:
        reasons.append(f"MuJoCo warned while simulating the drop of {oid!r}: {', '.join(warnings)}")
    if timed_out:
        reasons.append(f"objects still moving {timeout_s:g} s after {oid!r} was dropped at step {step}")
    if not reasons:
        reasons += check(new.g1).reasons
    return DropResult(
        step=step,
        dropped_object=oid,
        rest_pose=poses[k],
        settle_time_s=settle_time,
        timed_out=timed_out,
        g1=new.g1,
        feasible=not reasons,
        reasons=reasons,
        holder=scene.robots[r].id,
        release_velocity=tuple(float(x) for x in (*v, *ang[r])),
        disturbed=new.disturbed,
        warnings=warnings,
    )


def _holders(executor: Executor) -> dict[str, str]:
    """Object id → the robot holding it; of two holding one object (a handover), the one that keeps it."""
    held = executor.holding
    after = executor.trajectory.held[min(executor.step + 1, executor.trajectory.steps - 1)]
    out: dict[str, str] = {}
    for k in sorted({int(o) for o in held if o != NOT_HELD}):
        robots = [int(r) for r in np.flatnonzero(held == k)]
        keeper = next((r for r in robots if after[r] == k), robots[0])
        out[executor.scene.objects[k].id] = executor.scene.robots[keeper].id
    return out


def _pose(pos: Array, quat: Array) -> Pose:
    p = (float(pos[0]), float(pos[1]), float(pos[2]))
    w, x, y, z = (float(c) for c in quat)
    return Pose(pos=p, quat=(w, x, y, z))
