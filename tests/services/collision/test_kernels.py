"""Compiled primitives against brute force; FK and sphere placement against the kinematics module."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from services.collision import kernels as kn
from services.collision.world import STEP_RADIUS_FLOOR, build_world
from services.kinematics.transforms import quat_to_matrix
from services.kinematics.ur5e import link_frames
from tests.services.collision.scenes import arm_and_box, four_arms


def _rot(rng: np.random.Generator) -> np.ndarray:
    return quat_to_matrix(rng.normal(size=4))


def _box_distance(p: np.ndarray, c: np.ndarray, R: np.ndarray, h: np.ndarray) -> float:
    local = R.T @ (p - c)
    return float(np.linalg.norm(local - np.clip(local, -h, h)))


def test_sphere_sphere_and_sphere_box() -> None:
    rng = np.random.default_rng(0)
    for _ in range(3000):
        a = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(0.01, 0.5, 1)])
        b = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(0.01, 0.5, 1)])
        assert kn.sphere_sphere(a, b) == (np.linalg.norm(a[:3] - b[:3]) < a[3] + b[3])
        c, R, h = rng.uniform(-0.5, 0.5, 3), _rot(rng), rng.uniform(0.01, 0.4, 3)
        assert kn.sphere_box(a, c, R, h) == (_box_distance(a[:3], c, R, h) < a[3])


def test_box_box_against_sampling() -> None:
    """Overlap found by sampling points of A inside B implies SAT overlap; separated pairs are not."""
    rng = np.random.default_rng(1)
    agree = 0
    for _ in range(400):
        cA, RA, hA = rng.uniform(-0.3, 0.3, 3), _rot(rng), rng.uniform(0.02, 0.3, 3)
        cB, RB, hB = rng.uniform(-0.3, 0.3, 3), _rot(rng), rng.uniform(0.02, 0.3, 3)
        pts = cA + rng.uniform(-hA, hA, size=(4000, 3)) @ RA.T
        local = (pts - cB) @ RB
        sampled = bool(np.all(np.abs(local) <= hB, axis=1).any())
        sat = kn.box_box(cA, RA, hA, cB, RB, hB)
        if sampled:
            assert sat
        agree += sampled == sat
        # pushed apart along a random direction beyond both bounding radii: never overlapping
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        far = cA + d * (np.linalg.norm(hA) + np.linalg.norm(hB) + 0.01)
        assert not kn.box_box(cA, RA, hA, far, RB, hB)
    assert agree > 350


def test_box_box_face_contact_exact() -> None:
    eye = np.eye(3)
    h = np.array([0.1, 0.1, 0.1])
    assert kn.box_box(np.zeros(3), eye, h, np.array([0.199, 0.0, 0.0]), eye, h)
    assert not kn.box_box(np.zeros(3), eye, h, np.array([0.201, 0.0, 0.0]), eye, h)


def test_fk_and_spheres_match_the_kinematics() -> None:
    world, info = build_world(arm_and_box())
    rng = np.random.default_rng(2)
    model = info.models[0]
    links = model.links
    for _ in range(20):
        q = rng.uniform(-3, 3, 6)
        F = kn.world_frames(world, 0, q)
        expect = world.mount[0] @ link_frames(q)
        assert np.abs(F - expect).max() < 1e-12
        S = kn.robot_spheres(world, 0, q)
        local = model.spheres
        placed = np.einsum("sij,sj->si", expect[links, :3, :3], local[:, :3]) + expect[links, :3, 3]
        assert np.abs(S[:, :3] - placed).max() < 1e-12
        assert np.array_equal(S[:, 3], local[:, 3])


def test_group_and_link_bounds_contain_their_spheres() -> None:
    world, info = build_world(arm_and_box("gripper"))
    m = info.models[0]
    for g in range(len(m.group_link)):
        s = m.spheres[m.group_start[g] : m.group_start[g + 1]]
        b = world.grp_bound[0, g]
        assert np.all(np.linalg.norm(s[:, :3] - b[:3], axis=1) + s[:, 3] <= b[3] + 1e-12)
    links = m.links
    for link in range(8):
        s = m.spheres[links == link]
        if len(s):
            b = world.link_bound[0, link]
            assert np.all(np.linalg.norm(s[:, :3] - b[:3], axis=1) + s[:, 3] <= b[3] + 1e-12)


def test_reach_bounds_every_sphere() -> None:
    world, _ = build_world(arm_and_box("gripper"))
    rng = np.random.default_rng(3)
    for _ in range(200):
        S = kn.robot_spheres(world, 0, rng.uniform(-3.2, 3.2, 6))
        assert np.all(np.linalg.norm(S[:, :3] - world.shoulder[0], axis=1) + S[:, 3] <= world.reach[0] + 1e-12)


def test_check_batch_agrees_with_single_checks() -> None:
    world, _ = build_world(arm_and_box())
    rng = np.random.default_rng(4)
    qs = rng.uniform(-3.1, 3.1, size=(300, 1, 6))
    batch = kn.check_batch(world, qs)
    single = np.array([kn.robot_vs_static(world, 0, q[0]) for q in qs])
    assert np.array_equal(batch, single)
    assert 0.1 < batch.mean() < 0.95


@njit(cache=True)
def _count_valid(world, qs, tl):  # type: ignore[no-untyped-def]
    """Planner-style use from compiled code (module level, so numba caches it)."""
    n = 0
    for i in range(qs.shape[0]):
        if kn.state_valid(world, 0, qs[i], 0.5, tl):
            n += 1
        if kn.motion_valid(world, 0, qs[i], 0.0, qs[(i + 1) % qs.shape[0]], 1.0, tl):
            n += 1
    return n


def test_checks_are_callable_from_numba() -> None:
    world, _ = build_world(arm_and_box())
    tl = kn.empty_timeline(world)
    qs = np.random.default_rng(5).uniform(-3, 3, size=(20, 6))
    expect = sum(kn.state_valid(world, 0, q, 0.5, tl) for q in qs)
    expect += sum(kn.motion_valid(world, 0, q, 0.0, qs[(i + 1) % 20], 1.0, tl) for i, q in enumerate(qs))
    assert _count_valid(world, qs, tl) == expect


@pytest.mark.parametrize("end_effector", ["vacuum", "gripper"])
def test_motion_substeps_keep_spheres_within_a_fraction_of_their_step_radius(end_effector: str) -> None:
    world, _ = build_world(arm_and_box(end_effector))  # type: ignore[arg-type]
    tl = kn.empty_timeline(world)
    rng = np.random.default_rng(6)
    step_radius = np.maximum(world.sph[0, : world.n_sph[0], 3], STEP_RADIUS_FLOOR)
    assert np.array_equal(world.step_radius[0, : world.n_sph[0]], step_radius)
    for _ in range(20):
        qa, qb = rng.uniform(-3, 3, 6), rng.uniform(-3, 3, 6)
        n = kn.motion_substeps(world, 0, qa, 0.0, qb, 5.0, tl)
        prev = kn.robot_spheres(world, 0, qa)
        for i in range(1, n + 1):
            cur = kn.robot_spheres(world, 0, qa + (qb - qa) * i / n)
            moved = np.linalg.norm(cur[:, :3] - prev[:, :3], axis=1)
            assert np.all(moved <= world.fraction * step_radius + 1e-12)
            prev = cur


def _seg_d2_brute(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    s = np.linspace(0, 1, 401)
    a = p0 + s[:, None] * (p1 - p0)
    b = q0 + s[:, None] * (q1 - q0)
    return float((((a[:, None] - b[None]) ** 2).sum(axis=2)).min())


def test_segment_distances_against_brute_force() -> None:
    rng = np.random.default_rng(7)
    for _ in range(300):
        W = rng.uniform(-1, 1, size=(1, 2, 2, 3))
        if rng.uniform() < 0.2:
            W[0, 1, 1] = W[0, 1, 0]  # a point
        if rng.uniform() < 0.2:
            W[0, 1] = W[0, 0] + rng.uniform(0, 1) * (W[0, 0, 1] - W[0, 0, 0])  # parallel
        got = kn._seg_seg_d2(W, 0, 0, 0, 1)
        want = _seg_d2_brute(W[0, 0, 0], W[0, 0, 1], W[0, 1, 0], W[0, 1, 1])
        assert got <= want + 1e-12 and got >= want - 2e-4
        S = rng.uniform(-1, 1, size=(1, 1, 4))
        d2 = kn._pt_seg_d2(S, 0, 0, W, 0, 0)
        assert abs(d2 - _seg_d2_brute(S[0, 0, :3], S[0, 0, :3], W[0, 0, 0], W[0, 0, 1])) < 2e-4


def test_group_capsules_contain_their_spheres() -> None:
    world, info = build_world(arm_and_box("gripper"))
    m = info.models[0]
    for g in range(len(m.group_link)):
        s = m.spheres[m.group_start[g] : m.group_start[g + 1]]
        p0, p1 = world.grp_seg[0, g]
        d = p1 - p0
        u = np.clip((s[:, :3] - p0) @ d / max(float(d @ d), 1e-18), 0, 1)
        dist = np.linalg.norm(s[:, :3] - (p0 + u[:, None] * d), axis=1)
        assert np.all(dist + s[:, 3] <= world.grp_rho[0, g] + 1e-12)


def test_sincos() -> None:
    for x in np.random.default_rng(8).uniform(-20, 20, 5000):
        s, c = kn.sincos(float(x))
        assert abs(s - np.sin(x)) < 1e-14 and abs(c - np.cos(x)) < 1e-14


def test_chain_shortcut_changes_nothing() -> None:
    """The floor test on the end spheres of a chain group gives the same answers as on every sphere."""
    world, _ = build_world(four_arms())
    assert world.grp_chain.sum() > 20
    qs = np.random.default_rng(9).uniform(-3.2, 3.2, size=(20000, 4, 6))
    plain = world._replace(grp_chain=np.zeros_like(world.grp_chain))
    assert np.array_equal(kn.check_batch(world, qs), kn.check_batch(plain, qs))


def test_capsule_groups_are_the_capsule_and_cylinder_geoms() -> None:
    import mujoco

    from services.scenes.builder import build

    scene = arm_and_box()
    model = build(scene, visual=False)
    world, info = build_world(scene, model)
    m = info.models[0]
    kinds = (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER)
    round_geoms = [
        g
        for g in range(model.ngeom)
        if int(model.geom_type[g]) in kinds
        and (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g])) or "").startswith("r0/")
    ]
    marked = np.flatnonzero(m.group_capsule > 0)
    assert len(marked) == len(round_geoms) > 0
    for g, geom in zip(marked, round_geoms, strict=True):
        radius, half = model.geom_size[geom, :2]
        assert world.grp_cap[0, g] == pytest.approx(radius + m.margin)
        assert world.grp_exact[0, g] == (int(model.geom_type[geom]) == mujoco.mjtGeom.mjGEOM_CAPSULE)
        p0, p1 = world.grp_seg[0, g]
        assert float(np.linalg.norm(p1 - p0)) == pytest.approx(2 * half)


def test_exact_capsules_only_drop_sphere_excess() -> None:
    """A capsule lies inside its spheres: testing it exactly flags a subset of the states the spheres flag."""
    world, _ = build_world(four_arms())
    qs = np.random.default_rng(10).uniform(-3.2, 3.2, size=(20000, 4, 6))
    exact = kn.check_batch(world, qs)
    spheres = kn.check_batch(world._replace(grp_cap=np.zeros_like(world.grp_cap)), qs)
    assert not (exact & ~spheres).any()
    assert exact.sum() < spheres.sum()
