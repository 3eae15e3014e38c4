"""Export of one plan to the TAPAS / thesis layout: a folder with the seven elements of a record.

```
{out}/{plan_id}/obj_file.json     objects in the TAPAS input format (shape, start/goal pose, parent)
                robot_file.json   robots in the TAPAS input format (base pose, parent, type, poses, vmax)
                metadata.json     the plan's index row (no sequence) and where its trajectory is stored
                plan.json         per robot, the timed actions (null when the writer gave none)
                scene.json        the SceneConfig
                sequence.json     the task sequence ({"tasks": [{"type", "robots", "object"}]})
                trajectory.json   ids, steps and the arrays q (T×R×6), ee (T×R×7), objects (T×O×7), held
```

``robot_file`` and ``obj_file`` are read back by ``retamp scene import``. The folder appears at once:
it is written under a temporary name and renamed.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from schemas.plan import Plan
from schemas.records import ConfigurationRecord, PlanRecord
from schemas.scene import SceneConfig
from schemas.trajectory import NOT_HELD, Trajectory
from services.dataset.fsutil import ensure_dir, fsync_dir, tmp_path, write_durable
from services.dataset.layout import LAYOUT_VERSION

ELEMENTS = ("obj_file", "robot_file", "metadata", "plan", "scene", "sequence", "trajectory")
TAPAS_TYPES = {"vacuum": "ur5_vacuum", "gripper": "ur5_gripper"}
WORLD = "world"
EE_FRAME = "{robot}_ee"


def robot_file(scene: SceneConfig) -> dict[str, Any]:
    return {
        "robots": [
            {
                "name": r.id,
                "base_pos": list(r.base.pos),
                "base_quat": list(r.base.quat),
                "parent": r.mount or WORLD,
                "type": TAPAS_TYPES[r.end_effector],
                "home_pose": list(r.home),
                "start_pose": list(r.start_q),
                "vmax": list(r.vmax),
            }
            for r in scene.robots
        ]
    }


def obj_file(scene: SceneConfig) -> dict[str, Any]:
    return {
        "objects": [
            {
                "name": o.id,
                "shape": list(o.size),
                "start_pos": list(o.start.pos),
                "start_quat": list(o.start.quat),
                "goal_pos": list(o.goal.pos),
                "goal_quat": list(o.goal.quat),
                "parent": EE_FRAME.format(robot=o.held_by) if o.held_by else WORLD,
            }
            for o in scene.objects
        ]
    }


def trajectory_json(traj: Trajectory, time_step_s: float) -> dict[str, Any]:
    held = [[None if i == NOT_HELD else traj.object_ids[i] for i in row] for row in traj.held.tolist()]
    return {
        "robot_ids": list(traj.robot_ids),
        "object_ids": list(traj.object_ids),
        "steps": traj.steps,
        "time_step_s": time_step_s,
        "q": traj.q.tolist(),
        "ee": traj.ee.tolist(),
        "objects": traj.objects.tolist(),
        "held": held,
    }


def elements(
    record: PlanRecord, configuration: ConfigurationRecord, trajectory: Trajectory, plan: Plan | None
) -> dict[str, Any]:
    """The seven elements as JSON-ready values."""
    scene = configuration.scene_config()
    metadata = record.model_dump(mode="json", exclude={"sequence"})
    metadata.update(layout_version=LAYOUT_VERSION, time_step_s=scene.time_step_s, feasible=configuration.feasible)
    return {
        "obj_file": obj_file(scene),
        "robot_file": robot_file(scene),
        "metadata": metadata,
        "plan": None if plan is None else plan.model_dump(mode="json"),
        "scene": scene.model_dump(mode="json"),
        "sequence": json.loads(record.sequence),
        "trajectory": trajectory_json(trajectory, scene.time_step_s),
    }


def export_tapas(
    out_dir: Path, record: PlanRecord, configuration: ConfigurationRecord, trajectory: Trajectory, plan: Plan | None
) -> Path:
    """Write ``out_dir/<plan_id>/`` with the seven elements; an existing export of the plan is replaced."""
    ensure_dir(out_dir)
    final = out_dir / record.plan_id
    tmp = tmp_path(final)
    try:
        tmp.mkdir()
        for name, value in elements(record, configuration, trajectory, plan).items():
            write_durable(tmp / f"{name}.json", json.dumps(value, indent=2).encode())
        old = tmp_path(final) if final.exists() else None
        if old is not None:
            final.rename(old)
        tmp.rename(final)
        fsync_dir(out_dir)
        if old is not None:
            shutil.rmtree(old)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    return final
