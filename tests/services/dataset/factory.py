"""Tiny records and trajectories for the store tests (no planning, no MuJoCo)."""

from __future__ import annotations

import numpy as np

from schemas import Bounds, ObjectConfig, Pose, RobotConfig, SceneConfig, Sequence, Task
from schemas.plan import Action, Plan, RobotPlan
from schemas.records import ConfigurationRecord, PlanRecord
from schemas.trajectory import Trajectory
from services.dataset import PlanEntry

CODE_VERSION = "test-1"


def scene(family: str = "random", robots: int = 2, objects: int = 2, shift: float = 0.0) -> SceneConfig:
    """``robots`` arms on a line and ``objects`` boxes in front; ``shift`` moves the boxes (a new content)."""
    return SceneConfig(
        family=family,  # type: ignore[arg-type]
        robots=[RobotConfig(id=f"r{i}", base=Pose(pos=(0.8 * i, 0.0, 0.0))) for i in range(robots)],
        objects=[
            ObjectConfig(
                id=f"b{j}",
                size=(0.06, 0.06, 0.06),
                start=Pose(pos=(0.5 + shift, 0.1 * j, 0.03)),
                goal=Pose(pos=(0.0, 0.5 + 0.1 * j, 0.03)),
            )
            for j in range(objects)
        ],
        workspace=Bounds(lo=(-2.0, -2.0, 0.0), hi=(4.0, 2.0, 1.5)),
    )


def sequence(sc: SceneConfig, rotate: int = 0) -> Sequence:
    """Each object picked by one robot; ``rotate`` changes the assignment (a different sequence)."""
    n = len(sc.robots)
    return Sequence(
        tasks=tuple(
            Task(type="pick", robots=(sc.robots[(j + rotate) % n].id,), object=o.id) for j, o in enumerate(sc.objects)
        )
    )


def trajectory(sc: SceneConfig, steps: int, seed: int = 0) -> Trajectory:
    rng = np.random.default_rng(seed)
    R, n_obj = len(sc.robots), len(sc.objects)
    held = np.full((steps, R), -1, dtype=np.int64)
    held[steps // 3 : 2 * steps // 3, 0] = 0
    return Trajectory(
        robot_ids=tuple(r.id for r in sc.robots),
        object_ids=tuple(o.id for o in sc.objects),
        q=rng.normal(size=(steps, R, 6)),
        ee=rng.normal(size=(steps, R, 7)),
        objects=rng.normal(size=(steps, n_obj, 7)),
        held=held,
    )


def timed_plan(sc: SceneConfig, seq: Sequence, makespan: int) -> Plan:
    return Plan(
        sequence=seq,
        robots=[
            RobotPlan(robot=r.id, actions=[Action(kind="move", t_start=0, t_end=makespan, label="carry")])
            for r in sc.robots
        ],
        makespan=makespan,
    )


def config(sc: SceneConfig, parent: str | None = None, drop_step: int | None = None) -> ConfigurationRecord:
    return ConfigurationRecord.from_scene(sc, parent_plan_id=parent, drop_step=drop_step)


def entry(
    cfg: ConfigurationRecord,
    rotate: int = 0,
    makespan: int | None = 12,
    status: str = "success",
    seed: int = 0,
    with_plan: bool = True,
) -> PlanEntry:
    """A plan of ``cfg``; successful plans carry a trajectory of ``makespan + 1`` steps."""
    sc = cfg.scene_config()
    seq = sequence(sc, rotate)
    record = PlanRecord.for_sequence(
        cfg,
        seq,
        seed=seed,
        code_version=CODE_VERSION,
        status=status,  # type: ignore[arg-type]
        planning_time_s=0.25,
        makespan=makespan if status == "success" else None,
        failure_reason=None if status == "success" else "no path",
    )
    if status != "success" or makespan is None:
        return PlanEntry(record)
    plan = timed_plan(sc, seq, makespan) if with_plan else None
    return PlanEntry(record, trajectory(sc, makespan + 1, seed=rotate * 101 + seed), plan)
