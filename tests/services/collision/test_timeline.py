"""Checks against other robots' planned motions: exact at fractional times, held past the last step."""

from __future__ import annotations

import numpy as np

from services.collision import kernels as kn
from services.collision.world import build_world
from tests.services.collision.scenes import arm_and_box, facing_arms

HOME = np.array([-np.pi / 2, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


def _reaching(world) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """(q_a, q_b): robot a reaching towards b, and a pose of b that hits it (each free on its own)."""
    rng = np.random.default_rng(0)
    qa = np.array([0.0, -1.2, 1.2, -1.5, -1.5, 0.0])
    assert not kn.robot_vs_static(world, 0, qa)
    for _ in range(20000):
        qb = rng.uniform(-3, 3, 6)
        if not kn.robot_vs_static(world, 1, qb) and kn.robot_vs_robot(world, 0, qa, 1, qb):
            return qa, qb
    raise AssertionError("no colliding pose of b found")


def test_empty_timeline_is_static_and_self() -> None:
    world, _ = build_world(arm_and_box())
    tl = kn.empty_timeline(world)
    rng = np.random.default_rng(1)
    for q in rng.uniform(-3, 3, size=(300, 6)):
        assert kn.state_valid(world, 0, q, 3.7, tl) == (not kn.robot_vs_static(world, 0, q))


def test_state_valid_follows_the_other_robot_in_time() -> None:
    world, _ = build_world(facing_arms())
    qa, qb_hit = _reaching(world)
    q_far = np.array([np.pi, -np.pi / 2, 0.3, -np.pi / 2, -np.pi / 2, 0.0])  # b turned away
    assert not kn.robot_vs_static(world, 1, q_far) and not kn.robot_vs_robot(world, 0, qa, 1, q_far)
    path = np.concatenate([np.tile(q_far, (5, 1)), q_far + np.linspace(0, 1, 6)[1:, None] * (qb_hit - q_far)])
    tl = kn.with_trajectory(world, kn.empty_timeline(world), 1, path)
    assert tl.n_steps[1] == 10 and tl.q.shape[1] >= 10
    for t in np.linspace(0.0, 14.0, 141):
        k = min(int(np.floor(t)), 9)
        a = t - k if k < 9 else 0.0
        qb = path[k] + a * (path[min(k + 1, 9)] - path[k])
        expect = not kn.robot_vs_robot(world, 0, qa, 1, qb)
        assert kn.state_valid(world, 0, qa, float(t), tl) == expect, t
    assert kn.state_valid(world, 0, qa, 2.0, tl)
    assert not kn.state_valid(world, 0, qa, 30.0, tl)  # b stays at its last pose
    # the timeline's bounds hold b at every step
    for k in range(10):
        S = kn.robot_spheres(world, 1, path[k])
        assert np.all(np.linalg.norm(S[:, :3] - tl.bound[1, k, :3], axis=1) + S[:, 3] <= tl.bound[1, k, 3] + 1e-9)
    tl = kn.with_trajectory(world, tl, 1, np.zeros((0, 6)))
    assert kn.state_valid(world, 0, qa, 30.0, tl)


def test_held_box_in_the_timeline() -> None:
    world, _ = build_world(facing_arms())
    q_far = np.array([np.pi, -np.pi / 2, 0.3, -np.pi / 2, -np.pi / 2, 0.0])
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.0, 0.25)  # a long box under b's EE
    held = np.array([False, True])
    tl = kn.with_trajectory(
        world,
        kn.empty_timeline(world),
        1,
        np.stack([q_far, q_far]),
        held_on=held,
        held_pose=T,
        held_h=(0.05, 0.05, 0.25),
    )
    assert tl.held_on[1, 1] and not tl.held_on[1, 0]
    # the box appears between the steps: a fractional time holds it already
    box = kn.held_box_world(
        world._replace(held_pose=tl.held_pose[:, 1].copy(), held_h=tl.held_h[:, 1].copy()), 1, q_far
    )
    assert np.linalg.norm(box[:3, 3] - kn.world_frames(world, 1, q_far)[7, :3, 3]) > 0.2


def test_motion_valid_catches_a_collision_between_free_ends() -> None:
    world, _ = build_world(arm_and_box())
    tl = kn.empty_timeline(world)
    # a stretched arm turning about the pan axis sweeps through the table (the only thing at that height)
    rng = np.random.default_rng(2)
    pans = np.linspace(-np.pi, np.pi, 721)
    for _ in range(200):
        arm = np.r_[0.0, rng.uniform(-2.0, -0.3), rng.uniform(-1.0, 1.0), rng.uniform(-3, 3, 3)]
        valid = np.array([kn.state_valid(world, 0, np.r_[p, arm[1:]], 0.0, tl) for p in pans])
        if 0.3 < valid.mean() < 0.95 and valid[0] and valid[-1]:
            break
    assert 0.3 < valid.mean() < 0.95
    hit = pans[~valid]
    # a free state on each side of a blocked stretch of pan angles, less than a turn apart
    i = int(np.argmax(~valid))
    lo = pans[i - 1] if i > 0 else None
    j = i + int(np.argmax(valid[i:]))
    assert lo is not None and valid[j]
    q1, q2 = np.r_[lo, arm[1:]], np.r_[pans[j], arm[1:]]
    assert kn.state_valid(world, 0, q1, 0.0, tl) and kn.state_valid(world, 0, q2, 10.0, tl)
    assert not kn.motion_valid(world, 0, q1, 0.0, q2, 10.0, tl)
    assert len(hit) < len(pans)
    # a small free motion next to it is valid
    q0 = np.r_[lo - 0.01, arm[1:]]
    assert not valid[i - 2] or kn.motion_valid(world, 0, q0, 0.0, q1, 1.0, tl)


def test_motion_valid_against_a_moving_robot() -> None:
    world, _ = build_world(facing_arms())
    qa, qb_hit = _reaching(world)
    q_far = np.array([np.pi, -np.pi / 2, 0.3, -np.pi / 2, -np.pi / 2, 0.0])
    path = np.stack([q_far, qb_hit, q_far])  # b swings in at step 1 and out again
    tl = kn.with_trajectory(world, kn.empty_timeline(world), 1, path)
    assert kn.state_valid(world, 0, qa, 0.0, tl) and kn.state_valid(world, 0, qa, 2.0, tl)
    assert not kn.motion_valid(world, 0, qa, 0.0, qa, 2.0, tl)  # waiting through step 1
    assert kn.motion_substeps(world, 0, qa, 0.0, qa, 2.0, tl) > 2


def test_path_valid_is_the_first_state_and_every_step() -> None:
    world, _ = build_world(facing_arms())
    qa, qb_hit = _reaching(world)
    q_far = np.array([np.pi, -np.pi / 2, 0.3, -np.pi / 2, -np.pi / 2, 0.0])
    b_path = np.concatenate([np.tile(q_far, (6, 1)), np.tile(qb_hit, (4, 1))])  # b arrives at step 6
    tl = kn.with_trajectory(world, kn.empty_timeline(world), 1, b_path)
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(60):
        path = np.ascontiguousarray(qa + np.cumsum(rng.normal(0.0, 0.01, (3, 6)), axis=0))
        t0 = float(rng.integers(0, 6))
        expect = kn.state_valid(world, 0, path[0], t0, tl) and all(
            kn.motion_valid(world, 0, path[i], t0 + i, path[i + 1], t0 + i + 1, tl) for i in range(2)
        )
        assert kn.path_valid(world, 0, path, t0, tl) == expect
        seen.add(expect)
    assert seen == {True, False}
