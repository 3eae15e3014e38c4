"""Features of eq. 3.2 / 3.3 on a hand-built example: every column where the module's table says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from retamp.errors import InvalidInputError
from schemas import Bounds, ObjectConfig, Pose, RobotConfig, SceneConfig, Sequence, Task
from services.kinematics.frames import ee_world
from services.learning.derived import DERIVED_COLUMNS
from services.learning.features import MAX_TASKS, SCENE_COLUMNS, UNIFIED_COLUMNS, columns, encode

Q0 = (0.1, -1.2, 1.3, -1.4, -1.5, 0.6)


def scene() -> SceneConfig:
    return SceneConfig(
        family="shelf",
        robots=[
            RobotConfig(id="a", base=Pose(pos=(0.0, 0.0, 0.0))),
            RobotConfig(id="b", base=Pose(pos=(1.0, 0.5, 0.2)), start=Q0),
        ],
        objects=[
            ObjectConfig(id="box0", size=(0.05, 0.06, 0.07), start=Pose(pos=(0.5, 0.1, 0.03)),
                         goal=Pose(pos=(0.2, 0.6, 0.03))),
            ObjectConfig(id="box1", size=(0.08, 0.08, 0.08), start=Pose(pos=(0.4, -0.2, 0.04)),
                         goal=Pose(pos=(0.7, 0.3, 0.04), quat=(0.0, 0.0, 0.0, 1.0))),
        ],
        workspace=Bounds(lo=(-2.0, -2.0, 0.0), hi=(2.0, 2.0, 1.5)),
    )


SEQ = Sequence(tasks=(Task(type="handover", robots=("b", "a"), object="box1"),
                      Task(type="pick", robots=("a",), object="box0")))


def row(x: np.ndarray, names: tuple[str, ...]) -> dict[str, float]:
    return dict(zip(names, (float(v) for v in x), strict=True))


def test_column_lists_follow_eq_3_2_and_3_3() -> None:
    assert len(SCENE_COLUMNS) == 56 and len(UNIFIED_COLUMNS) == 60
    assert SCENE_COLUMNS[:2] == ("type", "r1_0") and SCENE_COLUMNS[-3:] == ("a_x", "a_y", "a_z")
    assert UNIFIED_COLUMNS[21:25] == ("fam_random", "fam_husky", "fam_conveyor", "fam_shelf")
    assert [c for c in UNIFIED_COLUMNS if not c.startswith("fam_")] == list(SCENE_COLUMNS)
    assert columns(False) == (*SCENE_COLUMNS, *DERIVED_COLUMNS) and len(columns(True)) == 71
    assert columns(False, with_derived=False) == SCENE_COLUMNS


def test_a_hand_built_sequence_encodes_column_by_column() -> None:
    f = encode(scene(), [SEQ], unified=False, with_derived=False)
    assert f.x.shape == (1, MAX_TASKS, 56) and f.x.dtype == np.float32
    assert f.padding.tolist() == [[False, False, True, True, True, True, True, True]]
    assert not f.x[0, 2:].any()
    hand = row(f.x[0, 0], SCENE_COLUMNS)
    assert hand["type"] == 1.0
    assert hand["r1_1"] == 1.0 and hand["r2_0"] == 1.0 and sum(hand[f"r1_{i}"] for i in range(6)) == 1.0
    assert hand["o_1"] == 1.0 and sum(hand[f"o_{i}"] for i in range(8)) == 1.0
    assert (hand["b1_x"], hand["b1_y"], hand["b1_z"]) == pytest.approx((1.0, 0.5, 0.2))
    assert (hand["b2_x"], hand["b2_y"], hand["b2_z"]) == (0.0, 0.0, 0.0)
    assert [hand[f"q1_{i}"] for i in range(6)] == pytest.approx(Q0)
    assert [hand[f"q2_{i}"] for i in range(6)] == pytest.approx((-math.pi / 2, -math.pi / 2, math.pi / 2,
                                                                  -math.pi / 2, -math.pi / 2, 0.0))
    assert [hand[f"ps_{c}"] for c in ("x", "y", "z", "qw")] == pytest.approx((0.4, -0.2, 0.04, 1.0))
    assert [hand[f"pg_{c}"] for c in ("x", "qw", "qz")] == pytest.approx((0.7, 0.0, 1.0))
    assert [hand["a_x"], hand["a_y"], hand["a_z"]] == pytest.approx((0.08, 0.08, 0.08))
    pick = row(f.x[0, 1], SCENE_COLUMNS)
    assert pick["type"] == 0.0 and pick["r1_0"] == 1.0 and pick["o_0"] == 1.0
    assert not any(pick[c] for c in SCENE_COLUMNS if c.startswith(("r2_", "b2_", "q2_")))
    assert [pick["a_x"], pick["a_y"], pick["a_z"]] == pytest.approx((0.05, 0.06, 0.07))


def test_the_unified_row_adds_the_family_and_keeps_the_rest() -> None:
    scene_rows = encode(scene(), [SEQ], unified=False).x[0, :2]
    unified = encode(scene(), [SEQ], unified=True).x[0, :2]
    names = columns(True)
    fam = [names.index(f"fam_{f}") for f in ("random", "husky", "conveyor", "shelf")]
    assert unified[:, fam].tolist() == [[0, 0, 0, 1], [0, 0, 0, 1]]
    keep = [i for i, c in enumerate(names) if not c.startswith("fam_")]
    assert np.array_equal(unified[:, keep], scene_rows)


def test_order_changes_the_input() -> None:
    swapped = Sequence(tasks=(SEQ.tasks[1], SEQ.tasks[0]))
    f = encode(scene(), [SEQ, swapped], unified=False)
    base = len(SCENE_COLUMNS)
    assert np.array_equal(f.x[0, 0, :base], f.x[1, 1, :base]) and not np.array_equal(f.x[0], f.x[1])


def test_a_sequence_that_does_not_fit_is_refused() -> None:
    bad = Sequence(tasks=(Task(type="pick", robots=("zz",), object="box0"),))
    with pytest.raises(InvalidInputError, match=r"robot 'zz' is not in the scene; known: \['a', 'b'\]"):
        encode(scene(), [bad], unified=False)


def test_the_batched_encoder_agrees_with_the_row_definition() -> None:
    from services.learning.features import task_row

    for unified in (False, True):
        f = encode(scene(), [SEQ, Sequence(tasks=(SEQ.tasks[1],))], unified=unified, with_derived=False)
        assert np.array_equal(f.x[0, 0], task_row(scene(), SEQ.tasks[0], unified))
        assert np.array_equal(f.x[0, 1], task_row(scene(), SEQ.tasks[1], unified))
        assert np.array_equal(f.x[1, 0], task_row(scene(), SEQ.tasks[1], unified)) and not f.x[1, 1:].any()


def test_derived_columns_replay_the_hand_built_sequence() -> None:
    sc = scene()
    f = encode(sc, [SEQ], unified=False)
    hand, pick = (row(f.x[0, i, len(SCENE_COLUMNS):], DERIVED_COLUMNS) for i in (0, 1))
    a, b = (np.asarray(r.base.pos) for r in sc.robots)
    ee_a, ee_b = (ee_world(r, r.start_q)[:3, 3] for r in sc.robots)
    home_a, home_b = (ee_world(r, r.home)[:3, 3] for r in sc.robots)
    s1, g1 = np.array([0.4, -0.2, 0.04]), np.array([0.7, 0.3, 0.04])
    s0, g0 = np.array([0.5, 0.1, 0.03]), np.array([0.2, 0.6, 0.03])
    meet = np.array([0.5, 0.25, 0.2 + 0.163 + 0.25])

    def d(p: np.ndarray, q: np.ndarray) -> float:
        return float(np.linalg.norm(p - q))

    handed = max(d(ee_b, s1) + d(s1, meet), d(ee_a, meet))
    assert hand["d_reach"] == pytest.approx(d(ee_b, s1), rel=1e-5)
    assert hand["d_carry"] == pytest.approx(d(s1, meet), rel=1e-5)
    assert hand["d_pass"] == pytest.approx(d(ee_a, meet) + d(meet, g1), rel=1e-5)
    assert (hand["k1"], hand["k2"]) == (0.0, 0.0)
    assert hand["clock1"] == pytest.approx(handed, rel=1e-5)
    assert hand["clock2"] == pytest.approx(handed + d(meet, g1), rel=1e-5)
    assert hand["b1_start"] == pytest.approx(d(b, s1), rel=1e-5)
    assert hand["bp_goal"] == pytest.approx(d(a, g1), rel=1e-5)
    clock_a = handed + d(meet, g1) + d(g1, s0) + d(s0, g0)
    assert pick["d_reach"] == pytest.approx(d(g1, s0), rel=1e-5)
    assert pick["d_carry"] == pytest.approx(d(s0, g0), rel=1e-5)
    assert (pick["d_pass"], pick["k1"], pick["k2"], pick["clock2"]) == (0.0, 1.0, 0.0, 0.0)
    assert pick["clock1"] == pytest.approx(clock_a, rel=1e-5)
    assert (pick["b1_start"], pick["bp_goal"]) == pytest.approx((d(a, s0), d(a, g0)), rel=1e-5)
    span = max(clock_a + d(g0, home_a), handed + d(meet, home_b))
    assert hand["span"] == pick["span"] == pytest.approx(span, rel=1e-5)
    assert hand["load_max"] == pick["load_max"] == 2.0
    assert not f.x[0, 2:].any()


def test_derived_columns_tell_a_balanced_assignment_from_a_one_robot_one() -> None:
    sc = scene()
    alone = Sequence(tasks=(Task(type="pick", robots=("a",), object="box1"),
                            Task(type="pick", robots=("a",), object="box0")))
    shared = Sequence(tasks=(Task(type="pick", robots=("b",), object="box1"),
                             Task(type="pick", robots=("a",), object="box0")))
    f = encode(sc, [alone, shared], unified=False)
    span, load = (len(SCENE_COLUMNS) + DERIVED_COLUMNS.index(c) for c in ("span", "load_max"))
    assert f.x[0, 0, load] == 2.0 and f.x[1, 0, load] == 1.0
    assert f.x[1, 0, span] < f.x[0, 0, span]


def test_warm_up_compiles_the_replay_kernel() -> None:
    from services.learning.derived import _replay, warm_up

    warm_up()
    assert len(_replay.signatures) >= 1
