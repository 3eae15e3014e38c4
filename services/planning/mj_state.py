"""A scene's MuJoCo model as the planner and the validation read and write it: where each robot's joints and
each object's free joint live, what each geom belongs to, and carried objects following their holder's EE site."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from schemas import SceneConfig
from services.scenes.builder import ee_site

ARM_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
"""A UR5e's joints; the model names robot ``r``'s ``"{r}/{joint}_joint"``."""


def set_carried(data: mujoco.MjData, qpos_adr: int, site: int, T_ee_obj: NDArray[np.float64]) -> None:
    """Set the free joint at ``qpos_adr`` to the pose ``T_ee_obj`` (4×4) in the frame of ``site``, whose world
    pose ``mj_kinematics`` has computed from the robots' joints."""
    R = data.site_xmat[site].reshape(3, 3)
    data.qpos[qpos_adr : qpos_adr + 3] = data.site_xpos[site] + R @ T_ee_obj[:3, 3]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (R @ T_ee_obj[:3, :3]).ravel())
    data.qpos[qpos_adr + 3 : qpos_adr + 7] = quat


@dataclass(frozen=True)
class ModelIndex:
    """Where each robot's joints and each object's free joint live in qpos, and what each geom is."""

    robot_qpos: list[np.ndarray]
    object_qpos: list[int]
    geom_robot: np.ndarray  # robot index of a geom, -1 if none
    geom_tool: np.ndarray  # bool: the geom is part of the end effector (wrist 3 and below)
    geom_object: np.ndarray  # object index of a geom, -1 if none
    geom_support: np.ndarray  # bool: floor or obstacle
    geom_wall: np.ndarray  # bool
    ee_site: list[int]  # per robot, the site at its EE frame


def _subtree(model: mujoco.MjModel, root: int) -> set[int]:
    out = {root}
    for b in range(root + 1, model.nbody):
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


def model_index(model: mujoco.MjModel, scene: SceneConfig) -> ModelIndex:
    """The index of ``model``, built from ``scene`` by the scene builder."""
    robot_qpos = []
    geom_robot = np.full(model.ngeom, -1)
    geom_tool = np.zeros(model.ngeom, bool)
    body_robot = np.full(model.nbody, -1)
    tool_bodies: set[int] = set()
    for i, r in enumerate(scene.robots):
        adr = [int(model.jnt_qposadr[model.joint(f"{r.id}/{j}_joint").id]) for j in ARM_JOINTS]
        robot_qpos.append(np.array(adr))
        for b in range(model.nbody):
            if model.body(b).name.startswith(f"{r.id}/"):
                body_robot[b] = i
        tool_bodies |= _subtree(model, model.body(f"{r.id}/wrist_3_link").id)
    object_qpos = [int(model.jnt_qposadr[model.joint(f"object/{o.id}/free").id]) for o in scene.objects]
    geom_object = np.full(model.ngeom, -1)
    geom_support = np.zeros(model.ngeom, bool)
    geom_wall = np.zeros(model.ngeom, bool)
    object_names = {f"object/{o.id}": k for k, o in enumerate(scene.objects)}
    for g in range(model.ngeom):
        name = model.geom(g).name
        body = int(model.geom_bodyid[g])
        geom_robot[g] = body_robot[body]
        geom_tool[g] = body in tool_bodies
        if name in object_names:
            geom_object[g] = object_names[name]
        geom_support[g] = name == "floor" or name.startswith("obstacle/")
        geom_wall[g] = name.startswith("wall/")
    ee_sites = [model.site(ee_site(r.id)).id for r in scene.robots]
    return ModelIndex(robot_qpos, object_qpos, geom_robot, geom_tool, geom_object, geom_support, geom_wall, ee_sites)
