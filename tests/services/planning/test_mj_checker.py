"""The exact checker: MuJoCo collides only the pairs a query is about, and carried objects follow their holder."""

from __future__ import annotations

import numpy as np

from schemas.trajectory import NOT_HELD
from services.kinematics.frames import ee_world
from services.kinematics.transforms import translation
from services.planning.mj_checker import MjChecker
from services.planning.tracks import PlanState
from services.scenes.sampling import sample


def _checkers() -> tuple[MjChecker, MjChecker, PlanState]:
    scene = sample("conveyor", 1003, robots=4, objects=3)
    filtered, plain = MjChecker(scene), MjChecker(scene)
    plain._filtered = False  # every pair collided, as MuJoCo does by default
    state = PlanState.initial(np.array([r.home for r in scene.robots]), [NOT_HELD] * len(scene.robots))
    for c in (filtered, plain):
        c.reset(state)
    return filtered, plain, state


def test_filtering_pairs_changes_no_answer() -> None:
    filtered, plain, _ = _checkers()
    assert filtered._filtered
    rng = np.random.default_rng(0)
    rel = translation((0.0, 0.0, 0.05))
    answers = []
    for _ in range(300):
        r = int(rng.integers(filtered.n_robots))
        q = np.array(filtered.scene.robots[r].home) + rng.normal(0.0, 0.8, 6)
        held = int(rng.integers(-1, len(filtered.index.object_qpos)))
        args = (r, q, 0.0, held, NOT_HELD, bool(rng.integers(2)), rel if held >= 0 else None)
        a, b = filtered.free(*args), plain.free(*args)
        assert a == b
        answers.append(a)
    assert 0 < sum(answers) < len(answers)  # both kinds of answer were compared


def test_a_carried_object_sits_at_its_holders_ee() -> None:
    filtered, _, _ = _checkers()
    robot = filtered.scene.robots[1]
    q = np.array(robot.home) + 0.2
    rel = translation((0.01, -0.02, 0.06))
    filtered.free(1, q, 0.0, held=0, rel=rel)
    adr = filtered.index.object_qpos[0]
    expect = ee_world(robot, q) @ rel
    assert np.allclose(filtered.data.qpos[adr : adr + 3], expect[:3, 3], atol=1e-9)
    assert np.allclose(filtered.data.xmat[filtered.model.body("object/b0").id].reshape(3, 3), expect[:3, :3], atol=1e-9)


def test_kept_surroundings_give_the_answers_of_a_fresh_checker() -> None:
    """Surroundings kept per (robot, time, held) between resets answer as if computed anew, across resets."""
    checker, _, still = _checkers()
    scene = checker.scene
    home0 = np.array(scene.robots[0].home)
    path = home0 + np.linspace(0.0, 1.0, 12)[:, None] * np.array([0.8, -0.4, 0.3, 0.0, 0.5, 0.0])
    track = still.tracks[0].extended(path, 0)
    moving = still.with_track(0, track).with_grasp(0, 0, translation((0.0, 0.0, 0.05)))
    rng = np.random.default_rng(1)
    queries = []
    for _ in range(120):
        r = int(rng.integers(1, checker.n_robots))
        q = np.array(scene.robots[r].home) + rng.normal(0.0, 0.8, 6)
        t = float(rng.choice([0.0, 4.5, 11.0, float(rng.uniform(0.0, 14.0))]))
        queries.append((r, q, t, NOT_HELD, NOT_HELD, False, None, bool(rng.integers(2)), False))
    answers = {}
    for state in (moving, still, moving):
        checker.reset(state)
        for i, args in enumerate(queries * 2):
            fresh = MjChecker(scene) if i % 10 == 0 else None
            if fresh is not None:
                fresh.reset(state)
                assert checker.free(*args) == fresh.free(*args)
            answers[(id(state), i % len(queries))] = checker.free(*args)
    assert 0 < sum(answers.values()) < len(answers)
    different = [answers[(id(moving), i)] != answers[(id(still), i)] for i in range(len(queries))]
    assert any(different)  # the moving robot and its box were where the kept surroundings put them
