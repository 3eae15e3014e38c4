"""Side grasps of a box in the air: how the second robot of a handover takes it from the first."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from services.scenes.feasibility import GRASP_DEPTH, MAX_GRASP_WIDTH, grasp_frame

Array = NDArray[np.float64]
FACING = 0.5
"""A side face counts as turned towards the robot when its normal's cosine to the robot exceeds this."""


def side_grasps(size: tuple[float, float, float], T_obj: Array, towards: Array, end_effector: str) -> list[Array]:
    """EE poses (4×4, world) grasping a vertical face of the box that faces direction ``towards``.

    The EE z axis points into the face. Vacuum: the EE origin at the face centre, x along either face axis,
    both signs. Gripper: the closing axis across a face axis of at most ``MAX_GRASP_WIDTH``, the EE
    ``GRASP_DEPTH`` inside the face (less for thin boxes).
    """
    R, p = T_obj[:3, :3], T_obj[:3, 3]
    half = 0.5 * np.asarray(size, dtype=np.float64)
    out = []
    for axis in range(3):
        for face_sign in (1.0, -1.0):
            n = face_sign * R[:, axis]
            if abs(n[2]) > 0.5 or float(n @ towards) < FACING:
                continue
            z = -n
            face = p + n * half[axis]
            in_face = [a for a in range(3) if a != axis]
            if end_effector == "gripper":
                in_face = [a for a in in_face if size[a] <= MAX_GRASP_WIDTH]
                origin = face + z * min(GRASP_DEPTH, size[axis] / 2)
            else:
                origin = face
            out += [grasp_frame(z, sign * R[:, a], origin) for a in in_face for sign in (1.0, -1.0)]
    return out
