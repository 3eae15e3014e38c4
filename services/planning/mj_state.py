"""Writing a carried object into a MuJoCo state: it follows its holder's EE site rigidly."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray


def set_carried(data: mujoco.MjData, qpos_adr: int, site: int, T_ee_obj: NDArray[np.float64]) -> None:
    """Set the free joint at ``qpos_adr`` to the pose ``T_ee_obj`` (4×4) in the frame of ``site``, whose world
    pose ``mj_kinematics`` has computed from the robots' joints."""
    R = data.site_xmat[site].reshape(3, 3)
    data.qpos[qpos_adr : qpos_adr + 3] = data.site_xpos[site] + R @ T_ee_obj[:3, 3]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (R @ T_ee_obj[:3, :3]).ravel())
    data.qpos[qpos_adr + 3 : qpos_adr + 7] = quat
