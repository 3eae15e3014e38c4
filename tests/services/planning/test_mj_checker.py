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
