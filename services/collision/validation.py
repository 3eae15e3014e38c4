"""Measure the approximate model against MuJoCo's exact collision geometry on random states.

A MuJoCo state counts as colliding when a contact with ``dist < -tolerance`` (default 1 mm) joins a
robot geom and anything (another robot, an obstacle, the floor, an object), or two objects. Not
counted: walls (they only keep dropped objects in), pairs MuJoCo's own filter skips (it generates no
contact for them), contacts inside one robot's wrist-3 group and tool (the fingers against their own
gripper), and a held object against its holder's wrist 3 and tool. Held objects follow their holder's
EE frame (``ObjectConfig.grasp``); the other objects stay at their start pose.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from schemas import SceneConfig
from services.collision.batch import BatchChecker
from services.collision.kernels import check_batch
from services.collision.spheres import TOOL_LINK, robot_bodies
from services.collision.world import World, build_world
from services.kinematics.frames import pose_matrix
from services.kinematics.transforms import matrix_to_quat
from services.kinematics.ur5e import JOINT_LIMITS, JOINT_NAMES

Array = NDArray[np.float64]

PENETRATION_TOLERANCE = 0.001
TIMING_REPEATS = 3


@dataclass(frozen=True)
class ValidationReport:
    """Counts over ``states`` random full states (ours: :func:`check_batch`; exact: MuJoCo)."""

    states: int
    mujoco_colliding: int
    ours_colliding: int
    false_negatives: int
    """MuJoCo penetrates by more than the tolerance, ours says free: must be 0."""
    false_alarms: int
    """Ours says colliding, MuJoCo has no counted contact with ``dist < 0``."""
    false_alarm_rate: float
    """``false_alarms`` / states MuJoCo finds free."""
    worst_missed_penetration: float
    """Deepest MuJoCo penetration (m) among states ours calls free (0 when none penetrates)."""
    checks_per_s: float
    """One thread, as a planner's query runs (median of :data:`TIMING_REPEATS` timings)."""
    mujoco_checks_per_s: float
    """MuJoCo's ``mj_kinematics`` + ``mj_collision`` per state, one thread."""
    threaded_checks_per_s: float = 0.0
    """The same batch split over ``threads`` threads (:class:`~services.collision.batch.BatchChecker`)."""
    threads: int = 1

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


def sample_states(
    scene: SceneConfig, n: int, rng: np.random.Generator, *, near_home: float = 0.0, spread: float = 1.0
) -> Array:
    """``(n, R, 6)`` joint states: each joint uniform in ``[-π, π]`` (the elbow within its limits).

    The ±2π limits of the other joints repeat the same poses, so ``[-π, π]`` samples them all. A
    fraction ``near_home`` of the states instead puts every robot at its home pose plus a uniform offset
    in ``[-spread, spread]`` per joint (clipped to the limits): arms inside their usual workspace, where
    far fewer states collide, so the false-alarm rate is measured on many more free states.
    """
    lo = np.maximum(JOINT_LIMITS[:, 0], -np.pi)
    hi = np.minimum(JOINT_LIMITS[:, 1], np.pi)
    R = len(scene.robots)
    qs = rng.uniform(lo, hi, size=(n, R, 6))
    k = int(round(near_home * n))
    if k:
        home = np.array([r.home for r in scene.robots])
        near = home[None] + rng.uniform(-spread, spread, size=(k, R, 6))
        qs[:k] = np.clip(near, JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
    return np.ascontiguousarray(qs)


class MujocoChecker:
    """MuJoCo's verdict on full states of a scene's model (see the module docstring for what counts)."""

    def __init__(self, scene: SceneConfig, model: mujoco.MjModel) -> None:
        from services.scenes.builder import initial_data

        self.model = model
        self.data = initial_data(model, scene)
        m = model
        self.qadr = np.array(
            [
                [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{r.id}/{j}")] for j in JOINT_NAMES]
                for r in scene.robots
            ]
        )
        robot_of = np.full(m.nbody, -1)
        tool_of = np.full(m.nbody, -1)
        for i, r in enumerate(scene.robots):
            _, link_of = robot_bodies(m, r.id)
            for b, link in link_of.items():
                robot_of[b] = i
                if link == TOOL_LINK:
                    tool_of[b] = i
        object_of = np.full(m.nbody, -1)
        for k, obj in enumerate(scene.objects):
            object_of[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"object/{obj.id}")] = k
        body = m.geom_bodyid
        self.g_robot = robot_of[body]
        self.g_tool = tool_of[body]
        self.g_object = object_of[body]
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
        self.g_wall = np.array([n.startswith("wall/") for n in names])
        self.held: list[tuple[int, int, int, Array]] = []  # (robot, object, qpos adr, T_ee_obj)
        rindex = {r.id: i for i, r in enumerate(scene.robots)}
        for k, obj in enumerate(scene.objects):
            if obj.held_by is not None and obj.grasp is not None:
                j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"object/{obj.id}/free")
                self.held.append((rindex[obj.held_by], k, int(m.jnt_qposadr[j]), pose_matrix(obj.grasp)))
        self.ee_site = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{r.id}/ee") for r in scene.robots]

    def _place_held(self) -> None:
        if not self.held:
            return
        mujoco.mj_kinematics(self.model, self.data)
        for r, _, adr, T_rel in self.held:
            E = np.eye(4)
            E[:3, :3] = self.data.site_xmat[self.ee_site[r]].reshape(3, 3)
            E[:3, 3] = self.data.site_xpos[self.ee_site[r]]
            T = E @ T_rel
            self.data.qpos[adr : adr + 3] = T[:3, 3]
            self.data.qpos[adr + 3 : adr + 7] = matrix_to_quat(T[:3, :3])

    def deepest(self, qs: Array) -> float:
        """Smallest counted contact distance (m) of one state ``qs`` ``(R, 6)`` (``inf``: no contact)."""
        m, d = self.model, self.data
        d.qpos[self.qadr] = qs
        self._place_held()
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        if d.ncon == 0:
            return float("inf")
        geom = d.contact.geom[: d.ncon]
        dist = d.contact.dist[: d.ncon]
        g1, g2 = geom[:, 0], geom[:, 1]
        r1, r2 = self.g_robot[g1], self.g_robot[g2]
        o1, o2 = self.g_object[g1], self.g_object[g2]
        counted = ((r1 >= 0) | (r2 >= 0) | ((o1 >= 0) & (o2 >= 0))) & ~self.g_wall[g1] & ~self.g_wall[g2]
        t1, t2 = self.g_tool[g1], self.g_tool[g2]
        counted &= ~((t1 >= 0) & (t1 == t2))
        for r, k, _, _ in self.held:
            counted &= ~(((t1 == r) & (o2 == k)) | ((t2 == r) & (o1 == k)))
        if not counted.any():
            return float("inf")
        return float(dist[counted].min())


def validate(
    scene: SceneConfig,
    n: int,
    *,
    seed: int = 0,
    model: mujoco.MjModel | None = None,
    world: World | None = None,
    tolerance: float = PENETRATION_TOLERANCE,
    near_home: float = 0.0,
    threads: int | None = None,
) -> ValidationReport:
    """Compare :func:`check_batch` with MuJoCo on ``n`` random full states of ``scene`` (:func:`sample_states`)."""
    if model is None:
        from services.scenes.builder import build

        model = build(scene, visual=False)
    if world is None:
        world, _ = build_world(scene, model)
    qs = sample_states(scene, n, np.random.default_rng(seed), near_home=near_home)
    check_batch(world, qs[:2])  # compile outside the timing
    ours = check_batch(world, qs)
    t_ours = _median_time(lambda: check_batch(world, qs))
    with BatchChecker(world, threads) as batch:
        if not np.array_equal(batch.check(qs), ours):
            raise AssertionError("threaded batch checks disagree with one thread")
        t_threads = _median_time(lambda: batch.check(qs))
        n_threads = batch.threads
    checker = MujocoChecker(scene, model)
    t0 = time.perf_counter()
    deepest = np.array([checker.deepest(q) for q in qs])
    t_mj = time.perf_counter() - t0
    mj_colliding = deepest < -tolerance
    mj_touching = deepest < 0.0
    missed = ~ours & mj_touching
    free = int((~mj_touching).sum())
    false_alarms = int((ours & ~mj_touching).sum())
    return ValidationReport(
        states=n,
        mujoco_colliding=int(mj_colliding.sum()),
        ours_colliding=int(ours.sum()),
        false_negatives=int((~ours & mj_colliding).sum()),
        false_alarms=false_alarms,
        false_alarm_rate=false_alarms / free if free else 0.0,
        worst_missed_penetration=float(max(0.0, -deepest[missed].min())) if missed.any() else 0.0,
        checks_per_s=n / t_ours if t_ours > 0 else float("inf"),
        mujoco_checks_per_s=n / t_mj if t_mj > 0 else float("inf"),
        threaded_checks_per_s=n / t_threads if t_threads > 0 else float("inf"),
        threads=n_threads,
    )


def _median_time(fn: Callable[[], object]) -> float:
    times = []
    for _ in range(TIMING_REPEATS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)
