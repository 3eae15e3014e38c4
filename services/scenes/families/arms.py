"""Placing UR5e arms: base poses that make the home pose face a direction, and home-pose clearance."""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cache

import numpy as np

from schemas import Pose, RobotConfig
from schemas.scene import UR5E_HOME
from services.kinematics import ee_in_mount, link_frames
from services.scenes.families.placement import yaw_quat

HOME_ARM_RADIUS = 0.07
"""Largest collision-capsule radius of the arm links above the shoulder (m), rounded up."""


@cache
def home_heading() -> float:
    """Direction (rad, in the mount frame) from the base to the EE at the Menagerie home pose."""
    p = ee_in_mount(UR5E_HOME, "vacuum")[:3, 3]
    return math.atan2(float(p[1]), float(p[0]))


def facing_yaw(direction: float) -> float:
    """Mount yaw that puts the home-pose EE in ``direction`` (rad, world) as seen from the base."""
    return math.remainder(direction - home_heading(), 2.0 * math.pi)


def base_pose(xy: tuple[float, float], z: float, yaw: float) -> Pose:
    return Pose(pos=(xy[0], xy[1], z), quat=yaw_quat(yaw))


@cache
def _home_points_mount() -> np.ndarray:
    """Mount-frame xy of the link origins from the upper arm to the flange at home, plus the EE."""
    frames = link_frames(UR5E_HOME)
    pts = [frames[i, :2, 3] for i in range(2, 8)]
    pts.append(ee_in_mount(UR5E_HOME, "vacuum")[:2, 3])
    return np.array(pts)


def home_polyline(robot: RobotConfig) -> np.ndarray:
    """World xy ``(k, 2)`` of the arm's chain at its home pose (a planar outline of where it stands)."""
    x, y, _ = robot.base.pos
    w, _, _, qz = robot.base.quat
    yaw = 2.0 * math.atan2(qz, w)
    c, s = math.cos(yaw), math.sin(yaw)
    pts = _home_points_mount()
    return np.column_stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]])


def _segment_distance(p: np.ndarray, q: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance between the 2-D segments pq and ab (exact: the minimum over endpoint projections)."""

    def point_segment(x: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
        d = v - u
        t = 0.0 if not d.any() else float(np.clip(np.dot(x - u, d) / np.dot(d, d), 0.0, 1.0))
        return float(np.linalg.norm(x - (u + t * d)))

    def cross(o: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
        return float((u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0]))

    if cross(p, q, a) * cross(p, q, b) < 0 and cross(a, b, p) * cross(a, b, q) < 0:
        return 0.0
    return min(point_segment(p, a, b), point_segment(q, a, b), point_segment(a, p, q), point_segment(b, p, q))


def homes_clear(a: RobotConfig, b: RobotConfig, gap: float = 0.05) -> bool:
    """Whether two arms at home keep their planar outlines ``2·HOME_ARM_RADIUS + gap`` apart.

    Conservative (heights are ignored); MuJoCo has the last word in the feasibility check.
    """
    pa, pb = home_polyline(a), home_polyline(b)
    limit = 2.0 * HOME_ARM_RADIUS + gap
    return all(
        _segment_distance(pa[i], pa[i + 1], pb[j], pb[j + 1]) >= limit
        for i in range(len(pa) - 1)
        for j in range(len(pb) - 1)
    )


def all_homes_clear(robots: Sequence[RobotConfig], gap: float = 0.05) -> bool:
    return all(homes_clear(robots[i], robots[j], gap) for i in range(len(robots)) for j in range(i + 1, len(robots)))
