"""The planner's checker: timeline rows written lazily and only where a track changed equal rows written anew."""

from __future__ import annotations

import numpy as np

from schemas.trajectory import NOT_HELD
from services.kinematics.transforms import translation
from services.planning.fast_checker import FastChecker
from services.planning.tracks import PlanState
from services.scenes.sampling import sample


def _rows(checker: FastChecker) -> dict[str, np.ndarray]:
    tl = checker.timeline
    out = {"n_steps": tl.n_steps.copy()}
    for r, n in enumerate(tl.n_steps.tolist()):
        for name in ("q", "held_on", "held_pose", "held_h", "bound", "step_disp", "step_ratio"):
            out[f"{name}{r}"] = getattr(tl, name)[r, :n].copy()
    return out


def test_rows_after_resets_and_extensions_equal_rows_written_anew() -> None:
    scene = sample("conveyor", 1003, robots=4, objects=3)
    initial = PlanState.initial(np.array([r.home for r in scene.robots]), [NOT_HELD] * len(scene.robots))
    rng = np.random.default_rng(2)
    home0 = np.array(scene.robots[0].home)
    first = initial.tracks[0].extended(home0 + np.linspace(0.0, 0.4, 9)[:, None], NOT_HELD)
    a = initial.with_track(0, first)
    second = first.extended(first.q_end + np.linspace(0.0, 0.3, 7)[:, None] * np.array([1, -1, 0, 1, 0, 0]), 0)
    b = a.with_track(0, second).with_grasp(0, 0, translation((0.0, 0.0, 0.05)))
    other = initial.tracks[2].extended(np.array(scene.robots[2].home) + rng.normal(0.0, 0.05, (5, 6)), NOT_HELD)
    c = b.with_track(2, other)
    checker = FastChecker(scene)
    for state in (initial, a, b, initial, a, c, b, initial, c):  # a -> b and a -> c extend track 0
        checker.reset(state)
        fresh = FastChecker(scene)
        fresh.reset(state)
        got, want = _rows(checker), _rows(fresh)
        assert got.keys() == want.keys()
        for key in want:
            assert np.array_equal(got[key], want[key]), key
        for _ in range(20):
            r = int(rng.integers(4))
            q = np.array(scene.robots[r].home) + rng.normal(0.0, 0.5, 6)
            t = float(rng.uniform(0.0, 20.0))
            for alone in (False, True):
                assert checker.free(r, q, t, alone=alone) == fresh.free(r, q, t, alone=alone)
