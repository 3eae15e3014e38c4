"""Sphere models against the compiled MuJoCo model: every collision geom is inside its group's spheres."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from schemas.scene import EndEffector
from services.collision import spheres as sp
from services.scenes.builder import build
from tests.services.collision.scenes import arm_and_box, facing_arms


def _pose(xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = xmat.reshape(3, 3)
    T[:3, 3] = xpos
    return T


def _solid_points(model: mujoco.MjModel, g: int, rng: np.random.Generator, n: int) -> np.ndarray:
    """Random points of geom ``g``'s solid (its own frame), boundary-heavy."""
    t, size = int(model.geom_type[g]), model.geom_size[g]
    if t == mujoco.mjtGeom.mjGEOM_MESH:
        verts = sp._mesh_hull(model, int(model.geom_dataid[g]))
        w = rng.exponential(size=(n, len(verts))) ** 6
        w /= w.sum(axis=1, keepdims=True)
        return np.concatenate([verts, w @ verts])
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        u = rng.uniform(-1, 1, size=(n, 3))
        u[np.arange(n), rng.integers(0, 3, n)] = rng.choice([-1.0, 1.0], n)  # on a face
        return u * size
    r = size[0]
    d = rng.normal(size=(n, 2))
    d = d / np.linalg.norm(d, axis=1, keepdims=True) * r * np.sqrt(rng.uniform(0.8, 1.0, (n, 1)))
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return np.column_stack([d, rng.uniform(-size[1], size[1], n)])
    assert t == mujoco.mjtGeom.mjGEOM_CAPSULE
    v = rng.normal(size=(n, 3))
    v = v / np.linalg.norm(v, axis=1, keepdims=True) * r
    v[:, 2] += np.where(v[:, 2] > 0, size[1], -size[1])
    return np.concatenate([np.column_stack([d, rng.uniform(-size[1], size[1], n)]), v])


@pytest.mark.parametrize("end_effector", ["vacuum", "gripper"])
def test_spheres_contain_every_collision_geom(end_effector: EndEffector) -> None:
    scene = arm_and_box(end_effector)
    model = build(scene, visual=False)
    m = sp.robot_sphere_model(model, "r0")
    link_body, link_of = sp.robot_bodies(model, "r0")
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    fingers = sp._finger_joints(model, "r0", link_of)
    samples = sp._finger_samples(model, "r0", fingers) if fingers else np.zeros((1, 0))
    adr = np.array([model.jnt_qposadr[j] for j in fingers], dtype=int)
    geoms = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in link_of and model.geom_contype[g]]
    for trial in range(6):
        data.qpos[:6] = rng.uniform(-3, 3, 6)
        # finger states along the closing, including between two recorded steps
        k = int(rng.integers(0, len(samples) - 1)) if len(samples) > 1 else 0
        if fingers:
            a = rng.uniform()
            data.qpos[adr] = samples[k] + a * (samples[k + 1] - samples[k]) if trial else samples[0]
        mujoco.mj_kinematics(model, data)
        for g in geoms:
            b = int(model.geom_bodyid[g])
            link = link_of[b]
            T_link = _pose(data.xpos[link_body[link]], data.xmat[link_body[link]])
            T = np.linalg.inv(T_link) @ _pose(data.geom_xpos[g], data.geom_xmat[g])
            pts = _solid_points(model, g, rng, 3000) @ T[:3, :3].T + T[:3, 3]
            # the open pose (trial 0) in the covers of a robot holding nothing, the closing in those of one holding
            off = sp.MODE_HELD if trial == 0 else sp.MODE_OPEN
            mine = [k for k, bs in enumerate(m.group_bodies) if b in bs and m.group_mode[k] != off]
            assert mine, f"geom {g} of body {b} has no group"
            spheres = np.concatenate([m.spheres[m.group_start[k] : m.group_start[k + 1]] for k in mine])
            inside = sp.cover.contains_points(spheres, pts)
            assert inside.all(), f"geom {g} ({model.body(b).name}): {np.sum(~inside)} points outside"


def test_open_cover_is_at_the_start_pose_of_the_fingers() -> None:
    """The open finger cover is built at the model's reference pose: the one every scene starts in."""
    from services.scenes.builder import initial_data

    scene = arm_and_box("gripper")
    model = build(scene, visual=False)
    _, link_of = sp.robot_bodies(model, "r0")
    fingers = sp._finger_joints(model, "r0", link_of)
    assert fingers
    adr = [int(model.jnt_qposadr[j]) for j in fingers]
    samples = sp._finger_samples(model, "r0", fingers)
    assert np.array_equal(samples[0], model.qpos0[adr])
    assert np.array_equal(initial_data(model, scene).qpos[adr], model.qpos0[adr])
    m = sp.robot_sphere_model(model, "r0")
    modes = set(m.group_mode.tolist())
    assert modes == {sp.MODE_ALWAYS, sp.MODE_OPEN, sp.MODE_HELD}
    open_, held = m.active(False), m.active(True)
    assert np.array_equal(open_ & held, m.group_mode == sp.MODE_ALWAYS) and np.all(open_ | held)
    vacuum = sp.robot_sphere_model(build(arm_and_box("vacuum"), visual=False), "r0")
    assert np.all(vacuum.group_mode == sp.MODE_ALWAYS)


def test_sphere_counts_and_margin() -> None:
    model = build(arm_and_box("vacuum"), visual=False)
    m = sp.robot_sphere_model(model, "r0")
    counts = np.bincount(m.links, minlength=8)
    assert counts[0] == 0 and counts[7] == 0 and counts[1:6].sum() > 50
    assert m.margin == sp.DEFAULT_MARGIN
    assert np.all(m.spheres[:, 3] > sp.DEFAULT_MARGIN)


def test_self_pairs_mirror_mujoco_parent_filter() -> None:
    model = build(arm_and_box("vacuum"), visual=False)
    m = sp.robot_sphere_model(model, "r0")
    links = {(int(m.group_link[a]), int(m.group_link[b])) for a, b in m.self_pairs}
    # MuJoCo skips parent-child bodies: every pair two or more links apart is checked
    expected = {(a, b) for a in range(1, 7) for b in range(a + 2, 7)}
    assert links == expected


def test_mujoco_filter_matches_contacts() -> None:
    """Bodies the filter keeps do produce contacts when their geoms overlap; filtered ones never do."""
    model = build(arm_and_box("gripper"), visual=False)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    _, link_of = sp.robot_bodies(model, "r0")
    seen: set[tuple[int, int]] = set()
    for _ in range(3000):
        data.qpos[:6] = rng.uniform(-3, 3, 6)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        for c in data.contact[: data.ncon]:
            b1, b2 = int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])
            if b1 in link_of and b2 in link_of:
                assert not sp.mujoco_filters(model, b1, b2)
                seen.add((min(b1, b2), max(b1, b2)))
    assert seen  # random arm states do fold the arm onto itself


def test_cache_is_per_geometry_not_per_place() -> None:
    model = build(facing_arms("gripper"), visual=False)
    a = sp.robot_sphere_model(model, "a")
    b = sp.robot_sphere_model(model, "b")
    assert np.array_equal(a.spheres, b.spheres)
    assert all(model.body(x).name.startswith("b/") for bs in b.group_bodies for x in bs)
