"""Import of TAPAS / 24-data-gen input files as a SceneConfig.

Mapping (see also README, "Importing TAPAS scenarios"):

- robot file: a list of robot records, or an object mapping robot names to records, or
  ``{"robots": [...]}``. A record has ``base_pos`` (m), ``base_quat`` (w, x, y, z; normalised here),
  ``parent`` (the frame the base is fixed to), ``type`` (``ur5_vacuum`` | ``ur5_gripper``), and optional
  ``home_pose``, ``start_pose`` (6 joint angles, rad) and ``vmax`` (rad per step, one number or six).
  The UR5 of TAPAS becomes the Menagerie UR5e: same joint order and zero configuration; the base pose is
  taken as the pose of the robot's mount frame (the frame the Menagerie model is attached at).
- object file: the same three layouts; a record has ``shape`` (full extents, m), ``start_pos``,
  ``start_quat``, ``goal_pos``, ``goal_quat``, optional ``parent``. A parent naming a robot (or a frame
  whose name starts with a robot's name, such as its tool) means the object starts held by that robot.
- units are SI throughout (metres, radians); ids are the record names, or ``a0, a1, …`` and
  ``obj0, obj1, …`` when records have none.
- objects resting above the floor get a table (kind ``table``) under them whose top is the lowest object
  bottom, so that every box has a support; the drop workspace is the bounding box of the bases' reach.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from retamp.errors import InvalidInputError
from schemas import FAMILIES, ObjectConfig, Obstacle, Pose, RobotConfig, SceneConfig
from schemas.geometry import Bounds

ROBOT_TYPES = {"ur5_vacuum": "vacuum", "ur5_gripper": "gripper", "ur5e_vacuum": "vacuum", "ur5e_gripper": "gripper"}
UR5E_REACH = 0.85
"""Approximate reach of the UR5e (m), used for the drop workspace."""


def _records(raw: Any, what: str, default_prefix: str) -> list[tuple[str, Mapping[str, Any]]]:
    if isinstance(raw, Mapping) and what in raw:
        raw = raw[what]
    if isinstance(raw, Mapping):
        items = list(raw.items())
    elif isinstance(raw, list):
        items = [(str(r.get("name", f"{default_prefix}{i}")) if isinstance(r, Mapping) else "", r)
                 for i, r in enumerate(raw)]
    else:
        raise InvalidInputError(f"{what} file: expected a list of records or an object of named records")
    out: list[tuple[str, Mapping[str, Any]]] = []
    for name, rec in items:
        if not isinstance(rec, Mapping):
            raise InvalidInputError(f"{what} file: record {name!r} is not an object")
        out.append((name, rec))
    if not out:
        raise InvalidInputError(f"{what} file: no records")
    return out


def _vector(rec: Mapping[str, Any], key: str, n: int, where: str, default: Any = None) -> Any:
    """``n`` floats from ``rec[key]`` as a tuple (typed loosely: pydantic checks the shape)."""
    value = rec.get(key, default)
    if value is None:
        raise InvalidInputError(f"{where}: missing field {key!r} ({n} numbers)")
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{where}: field {key!r} must be {n} numbers") from exc
    if arr.size != n:
        raise InvalidInputError(f"{where}: field {key!r} has {arr.size} numbers; expected {n}")
    return tuple(float(x) for x in arr)


def _vmax(rec: Mapping[str, Any], where: str) -> Any:
    if "vmax" not in rec:
        return None
    value = rec["vmax"]
    if isinstance(value, int | float):
        return (float(value),) * 6
    return _vector(rec, "vmax", 6, where)


def _robot(name: str, rec: Mapping[str, Any]) -> RobotConfig:
    where = f"robot {name!r}"
    kind = str(rec.get("type", ""))
    if kind not in ROBOT_TYPES:
        raise InvalidInputError(f"{where}: type {kind!r} is not supported; allowed: {', '.join(ROBOT_TYPES)}")
    fields: dict[str, Any] = {
        "id": name,
        "end_effector": ROBOT_TYPES[kind],
        "base": Pose(pos=_vector(rec, "base_pos", 3, where), quat=_vector(rec, "base_quat", 4, where, (1, 0, 0, 0))),
    }
    if "home_pose" in rec:
        fields["home"] = _vector(rec, "home_pose", 6, where)
    if "start_pose" in rec:
        fields["start"] = _vector(rec, "start_pose", 6, where)
    vmax = _vmax(rec, where)
    if vmax is not None:
        fields["vmax"] = vmax
    return RobotConfig(**fields)


def _holder(parent: Any, robot_ids: list[str]) -> str | None:
    if not isinstance(parent, str) or not parent:
        return None
    for rid in sorted(robot_ids, key=len, reverse=True):
        if parent == rid or parent.startswith(rid):
            return rid
    return None


def import_tapas(robots_raw: Any, objects_raw: Any, family: str = "random") -> SceneConfig:
    """Build a SceneConfig from parsed TAPAS robot and object files."""
    from services.kinematics.frames import ee_world, object_in_ee
    from services.kinematics.transforms import matrix_to_pose, pose_to_matrix

    if family not in FAMILIES:
        raise InvalidInputError(f"unknown family {family!r}; known: {', '.join(FAMILIES)}")
    robots = [_robot(name, rec) for name, rec in _records(robots_raw, "robots", "a")]
    robot_ids = [r.id for r in robots]
    objects: list[ObjectConfig] = []
    for name, rec in _records(objects_raw, "objects", "obj"):
        where = f"object {name!r}"
        start = Pose(pos=_vector(rec, "start_pos", 3, where), quat=_vector(rec, "start_quat", 4, where, (1, 0, 0, 0)))
        goal = Pose(pos=_vector(rec, "goal_pos", 3, where), quat=_vector(rec, "goal_quat", 4, where, (1, 0, 0, 0)))
        holder = _holder(rec.get("parent"), robot_ids)
        grasp = None
        if holder is not None:
            robot = next(r for r in robots if r.id == holder)
            rel = object_in_ee(ee_world(robot, np.asarray(robot.start_q)), pose_to_matrix(start.pos, start.quat))
            pos, quat = matrix_to_pose(rel)
            grasp = Pose(pos=tuple(pos), quat=tuple(quat))
        objects.append(
            ObjectConfig(
                id=name, size=_vector(rec, "shape", 3, where), start=start, goal=goal, held_by=holder, grasp=grasp
            )
        )
    obstacles = _support_table(objects)
    return SceneConfig(
        family=family,  # type: ignore[arg-type]
        robots=robots,
        objects=objects,
        obstacles=obstacles,
        workspace=_workspace(robots),
    )


def _support_table(objects: list[ObjectConfig]) -> list[Obstacle]:
    """A table under the resting objects when they stand above the floor."""
    resting = [o for o in objects if o.held_by is None]
    if not resting:
        return []
    bottoms = [o.start.pos[2] - o.size[2] / 2 for o in resting]
    top = min(bottoms)
    if top < 0.01:
        return []
    pts = np.array([p for o in resting for p in (o.start.pos[:2], o.goal.pos[:2])])
    lo, hi = pts.min(axis=0) - 0.3, pts.max(axis=0) + 0.3
    centre = (lo + hi) / 2
    size = (float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(top))
    return [
        Obstacle(
            name="table",
            kind="table",
            size=size,
            pose=Pose(pos=(float(centre[0]), float(centre[1]), top / 2)),
        )
    ]


def _workspace(robots: list[RobotConfig]) -> Bounds:
    bases = np.array([r.base.pos for r in robots])
    lo = bases.min(axis=0) - UR5E_REACH
    hi = bases.max(axis=0) + UR5E_REACH
    return Bounds(lo=(float(lo[0]), float(lo[1]), 0.0), hi=(float(hi[0]), float(hi[1]), float(max(hi[2], 1.5))))
