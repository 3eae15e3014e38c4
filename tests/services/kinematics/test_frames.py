"""EE frames and the held-object transform against MuJoCo sites, a free box and a weld constraint."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from retamp.errors import UnknownNameError
from schemas import Pose, RobotConfig
from schemas.scene import EndEffector
from services.kinematics import frames, ur5e
from services.kinematics.transforms import pose_error, pose_to_matrix, rigid_inverse, wrap_angle
from tests.services.kinematics.mujoco_arm import arm_spec, pose_of, random_mount

TOL = 1e-6


def robot_at(pos: np.ndarray, quat: np.ndarray, end_effector: EndEffector = "vacuum") -> RobotConfig:
    x, y, z = (float(v) for v in pos)
    qw, qx, qy, qz = (float(v) for v in quat)
    return RobotConfig(id="r", end_effector=end_effector, base=Pose(pos=(x, y, z), quat=(qw, qx, qy, qz)))


def random_pose(rng: np.random.Generator, reach: float) -> np.ndarray:
    return pose_to_matrix(rng.uniform(-reach, reach, size=3), rng.normal(size=4))


def random_q(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(ur5e.JOINT_LIMITS[:, 0], ur5e.JOINT_LIMITS[:, 1])


def test_tool_offsets() -> None:
    assert frames.TOOL_OFFSET == {"vacuum": 0.104, "gripper": 0.169}
    with pytest.raises(UnknownNameError):
        frames.tool_offset("suction")


@pytest.mark.parametrize("end_effector", ["vacuum", "gripper"])
def test_ee_world_matches_a_mujoco_site(end_effector: EndEffector) -> None:
    rng = np.random.default_rng(21)
    pos, quat = random_mount(rng)
    m = arm_spec(pos, quat, ee_offsets={"ee": frames.TOOL_OFFSET[end_effector]}).compile()
    d = mujoco.MjData(m)
    robot = robot_at(pos, quat, end_effector)
    site = m.site("r/ee").id
    for _ in range(300):
        q = random_q(rng)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        dp, dr = pose_error(pose_of(d.site_xpos[site], d.site_xmat[site]), frames.ee_world(robot, q))
        assert dp < TOL and dr < TOL


@pytest.mark.parametrize("end_effector", ["vacuum", "gripper"])
def test_ik_ee_world_round_trip(end_effector: EndEffector) -> None:
    rng = np.random.default_rng(5)
    robot = robot_at(*random_mount(rng), end_effector=end_effector)
    for _ in range(300):
        q = random_q(rng)
        target = frames.ee_world(robot, q)
        sols = frames.ik_ee_world(robot, target)
        assert np.any(np.max(np.abs(wrap_angle(sols - q)), axis=1) < TOL)
        for s in sols:
            dp, dr = pose_error(frames.ee_world(robot, s), target)
            assert dp < TOL and dr < TOL
    assert frames.ik_ee_world(robot, frames.mount_matrix(robot) @ pose_to_matrix((3.0, 0.0, 0.0))).shape == (
        0,
        6,
    )


def test_object_transform_is_an_exact_inverse_pair() -> None:
    rng = np.random.default_rng(2)
    for _ in range(100):
        T_ee, T_rel = random_pose(rng, 2.0), random_pose(rng, 0.3)
        np.testing.assert_allclose(
            frames.object_in_ee(T_ee, frames.object_world(T_ee, T_rel)), T_rel, atol=1e-12
        )


def _place_free_box(m: mujoco.MjModel, d: mujoco.MjData, T_world_box: np.ndarray) -> None:
    adr = m.jnt_qposadr[m.body("box").jntadr[0]]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, T_world_box[:3, :3].flatten())
    d.qpos[adr : adr + 3] = T_world_box[:3, 3]
    d.qpos[adr + 3 : adr + 7] = quat


def test_held_object_matches_a_mujoco_free_box() -> None:
    rng = np.random.default_rng(13)
    pos, quat = random_mount(rng)
    robot = robot_at(pos, quat)
    m = arm_spec(pos, quat, ee_offsets={"ee": frames.TOOL_OFFSET["vacuum"]}, free_box=True).compile()
    d = mujoco.MjData(m)
    site, box = m.site("r/ee").id, m.body("box").id
    for _ in range(200):
        q, T_rel = random_q(rng), random_pose(rng, 0.2)
        T_obj = frames.object_world(frames.ee_world(robot, q), T_rel)
        d.qpos[:6] = q
        _place_free_box(m, d, T_obj)
        mujoco.mj_kinematics(m, d)
        T_box_mj = pose_of(d.xpos[box], d.xmat[box])
        T_ee_mj = pose_of(d.site_xpos[site], d.site_xmat[site])
        np.testing.assert_allclose(frames.object_in_ee(T_ee_mj, T_box_mj), T_rel, atol=1e-9)
        dp, dr = pose_error(T_box_mj, T_obj)
        assert dp < TOL and dr < TOL


def test_held_object_satisfies_a_mujoco_weld() -> None:
    """A site weld between the EE and a grasp site on the box at T_rel⁻¹ has zero residual."""
    rng = np.random.default_rng(17)
    pos, quat = random_mount(rng)
    robot = robot_at(pos, quat, "gripper")
    for _ in range(10):
        q, T_rel = random_q(rng), random_pose(rng, 0.2)
        spec = arm_spec(pos, quat, ee_offsets={"ee": frames.TOOL_OFFSET["gripper"]}, free_box=True)
        T_box_ee = rigid_inverse(T_rel)
        grasp_quat = np.zeros(4)
        mujoco.mju_mat2Quat(grasp_quat, T_box_ee[:3, :3].flatten())
        spec.body("box").add_site(name="grasp", pos=T_box_ee[:3, 3], quat=grasp_quat)
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_SITE, name1="r/ee", name2="grasp"
        )
        m = spec.compile()
        d = mujoco.MjData(m)
        d.qpos[:6] = q
        _place_free_box(m, d, frames.object_world(frames.ee_world(robot, q), T_rel))
        mujoco.mj_forward(m, d)
        weld = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert weld.sum() == 6
        assert np.max(np.abs(d.efc_pos[: d.nefc][weld])) < 1e-9


def test_schema_pose_conversions() -> None:
    pose = Pose(pos=(0.1, -0.2, 0.3), quat=(0.5, 0.5, -0.5, 0.5))
    back = frames.matrix_pose(frames.pose_matrix(pose))
    np.testing.assert_allclose(back.pos, pose.pos, atol=1e-15)
    np.testing.assert_allclose(back.quat, pose.quat, atol=1e-15)


def test_batched_ee_poses_are_the_single_ones() -> None:
    robot = RobotConfig(id="r", base=Pose(pos=(0.3, -0.2, 0.1), quat=(0.9, 0.0, 0.0, 0.436)), end_effector="gripper")
    qs = np.random.default_rng(3).uniform(-3.0, 3.0, size=(40, 6))
    batch = frames.ee_world_batch(robot, qs)
    assert batch.shape == (40, 4, 4)
    assert np.allclose(batch, [frames.ee_world(robot, q) for q in qs], atol=1e-12)
