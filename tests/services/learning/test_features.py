"""Features of eq. 3.2 / 3.3 on a hand-built example: every column where the module's table says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from retamp.errors import InvalidInputError
from schemas import Bounds, ObjectConfig, Pose, RobotConfig, SceneConfig, Sequence, Task
from services.learning.features import MAX_TASKS, SCENE_COLUMNS, UNIFIED_COLUMNS, encode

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


def test_a_hand_built_sequence_encodes_column_by_column() -> None:
    f = encode(scene(), [SEQ], unified=False)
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
    fam = [UNIFIED_COLUMNS.index(f"fam_{f}") for f in ("random", "husky", "conveyor", "shelf")]
    assert unified[:, fam].tolist() == [[0, 0, 0, 1], [0, 0, 0, 1]]
    keep = [i for i, c in enumerate(UNIFIED_COLUMNS) if not c.startswith("fam_")]
    assert np.array_equal(unified[:, keep], scene_rows)


def test_order_changes_the_input() -> None:
    swapped = Sequence(tasks=(SEQ.tasks[1], SEQ.tasks[0]))
    f = encode(scene(), [SEQ, swapped], unified=False)
    assert np.array_equal(f.x[0, 0], f.x[1, 1]) and not np.array_equal(f.x[0], f.x[1])


def test_a_sequence_that_does_not_fit_is_refused() -> None:
    bad = Sequence(tasks=(Task(type="pick", robots=("zz",), object="box0"),))
    with pytest.raises(InvalidInputError, match=r"robot 'zz' is not in the scene; known: \['a', 'b'\]"):
        encode(scene(), [bad], unified=False)


def test_the_batched_encoder_agrees_with_the_row_definition() -> None:
    from services.learning.features import task_row

    for unified in (False, True):
        f = encode(scene(), [SEQ, Sequence(tasks=(SEQ.tasks[1],))], unified=unified)
        assert np.array_equal(f.x[0, 0], task_row(scene(), SEQ.tasks[0], unified))
        assert np.array_equal(f.x[0, 1], task_row(scene(), SEQ.tasks[1], unified))
        assert np.array_equal(f.x[1, 0], task_row(scene(), SEQ.tasks[1], unified)) and not f.x[1, 1:].any()
