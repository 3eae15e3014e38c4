"""The joint replays: the task planner's clock with straight joint moves (free, or checked and waiting), as
feature columns."""

from __future__ import annotations

import numpy as np
import pytest

from schemas import Pose, SceneConfig, Sequence
from services.learning import joint_replay
from services.learning.candidates import sample_candidates
from services.learning.features import columns, encode, kind_of_width
from services.learning.joint_replay import (
    FAILED_STEPS,
    JOINT_COLUMNS,
    WAIT_COLUMNS,
    JointReplay,
    joint_columns,
    replay_of,
)
from services.scenes.sampling import sample


@pytest.fixture(scope="module")
def husky() -> tuple[SceneConfig, list[Sequence]]:
    scene = sample("husky", 5)  # three boxes, 24 sequences
    replay = JointReplay(scene)
    space = replay.planner.sequence_space()
    return scene, sample_candidates(space, 12, 0)


def test_the_replay_does_not_depend_on_what_was_timed_before(husky: tuple[SceneConfig, list[Sequence]]) -> None:
    scene, seqs = husky
    forward = JointReplay(scene)
    backward = JointReplay(scene)
    a = [forward.makespan(s) for s in seqs]
    b = [backward.makespan(s) for s in reversed(seqs)][::-1]
    np.testing.assert_array_equal(a, b)
    timed = np.asarray(a)[np.isfinite(a)]
    assert len(timed) >= len(a) - 2 and timed.min() > 0
    assert len(set(timed.tolist())) > 1  # the sequences of a configuration are told apart


def test_the_order_of_the_same_tasks_changes_the_time(husky: tuple[SceneConfig, list[Sequence]]) -> None:
    scene, seqs = husky
    replay = replay_of(scene)
    many = [s for s in seqs if len(s.tasks) >= 2]
    times = [(replay.makespan(s), replay.makespan(Sequence(tasks=tuple(reversed(s.tasks))))) for s in many]
    assert any(a != b for a, b in times if np.isfinite(a) and np.isfinite(b))


def test_a_task_without_a_grasp_is_flagged_not_timed(husky: tuple[SceneConfig, list[Sequence]]) -> None:
    scene, seqs = husky
    far = scene.objects[0].model_copy(update={"start": Pose(pos=(9.0, 9.0, 0.5))})
    moved = scene.model_copy(update={"objects": [far, *scene.objects[1:]]})
    uses_it = next(s for s in seqs if any(t.object == far.id for t in s.tasks))
    cols = joint_columns(moved, [uses_it])
    assert cols.tolist() == [[FAILED_STEPS, 1.0]]


def test_encoded_joint_columns_follow_the_derived_ones(husky: tuple[SceneConfig, list[Sequence]]) -> None:
    scene, seqs = husky
    plain = encode(scene, seqs, unified=False)
    joint = encode(scene, seqs, unified=False, joint=True)
    assert joint.x.shape[-1] == len(columns(False, True, True)) == plain.x.shape[-1] + len(JOINT_COLUMNS)
    np.testing.assert_array_equal(joint.x[..., : plain.x.shape[-1]], plain.x)
    spans = np.array([replay_of(scene).makespan(s) for s in seqs], dtype=np.float32)
    for b, seq in enumerate(seqs):
        n = len(seq.tasks)
        failed = bool(np.isnan(spans[b]))
        assert (joint.x[b, :n, -2] == (FAILED_STEPS if failed else spans[b])).all()
        assert (joint.x[b, :n, -1] == failed).all()
        assert not joint.x[b, n:, -2:].any()


def test_a_models_width_names_its_feature_set() -> None:
    for unified in (False, True):
        assert kind_of_width(len(columns(unified, False)), unified) == (False, False, False)
        assert kind_of_width(len(columns(unified, True)), unified) == (True, False, False)
        assert kind_of_width(len(columns(unified, True, True)), unified) == (True, True, False)
        assert kind_of_width(len(columns(unified, True, True, True)), unified) == (True, True, True)
    with pytest.raises(ValueError, match="no feature set of a scene model is 3 columns wide"):
        kind_of_width(3, False)
    with pytest.raises(ValueError, match="follow the derived ones"):
        columns(False, False, True)
    with pytest.raises(ValueError, match="follow the joint replay's"):
        columns(False, True, False, True)


def test_the_waiting_replay_counts_where_the_free_one_lets_arms_pass_through_each_other(
    husky: tuple[SceneConfig, list[Sequence]],
) -> None:
    scene, seqs = husky
    free = joint_columns(scene, seqs)
    waiting = joint_columns(scene, seqs, waits=True)
    assert replay_of(scene, waits=True) is not replay_of(scene)
    state = replay_of(scene, waits=True).planner.planned_state(seqs[int(np.argmax(waiting[:, 1]))])
    assert joint_replay.blocked_moves(state) == int(waiting[:, 1].max())
    failed = free[:, 1] > 0
    assert (~failed).any() and (waiting[~failed, 0] >= free[~failed, 0]).all()  # the same choices, and waits
    assert (waiting[failed] == [FAILED_STEPS, 0.0]).all()  # no configuration for a task: no way for either
    assert (waiting[~failed, 1] > 0).any()  # two arms on one base: some sequences run into the other arm
    assert len(set(waiting[~failed, 1].tolist())) > 1  # and some more often than others
    again = JointReplay(scene, waits=True)
    np.testing.assert_array_equal([again.makespan(s) for s in reversed(seqs)][::-1],
                                  [replay_of(scene, waits=True).makespan(s) for s in seqs])


def test_encoded_waiting_columns_follow_the_joint_ones(husky: tuple[SceneConfig, list[Sequence]]) -> None:
    scene, seqs = husky
    joint = encode(scene, seqs, unified=True, joint=True)
    both = encode(scene, seqs, unified=True, joint=True, waits=True)
    assert both.x.shape[-1] == len(columns(True, True, True, True)) == joint.x.shape[-1] + len(WAIT_COLUMNS)
    np.testing.assert_array_equal(both.x[..., : joint.x.shape[-1]], joint.x)
    waiting = joint_columns(scene, seqs, waits=True)
    for b, seq in enumerate(seqs):
        n = len(seq.tasks)
        np.testing.assert_array_equal(both.x[b, :n, -2:], np.repeat(waiting[b][None], n, axis=0))
        assert not both.x[b, n:, -2:].any()


def test_the_cache_keeps_the_latest_configurations(monkeypatch: pytest.MonkeyPatch,
                                                   husky: tuple[SceneConfig, list[Sequence]]) -> None:
    scene, _ = husky
    monkeypatch.setattr(joint_replay, "CACHED_SCENES", 1)
    first = replay_of(scene)
    assert replay_of(scene) is first
    replay_of(sample("husky", 6))
    assert replay_of(scene) is not first


def test_the_two_replays_of_a_scene_share_its_candidates(husky: tuple[SceneConfig, list[Sequence]]) -> None:
    scene, seqs = husky
    free = JointReplay(scene)
    waiting = JointReplay(scene, waits=True, like=free)
    assert waiting.planner._candidates is free.planner._candidates
    alone = JointReplay(scene, waits=True)
    np.testing.assert_array_equal([waiting.makespan(s) for s in seqs], [alone.makespan(s) for s in seqs])
    with pytest.raises(ValueError, match="one scene"):
        JointReplay(sample("husky", 6), like=free)


def test_a_move_that_the_scene_alone_blocks_is_made_at_once_not_counted_as_blocked() -> None:
    from services.collision.kernels import path_valid
    from services.planning.motion import MotionQuery, densify

    scene = sample("shelf", 3)
    planner = JointReplay(scene, waits=True).planner
    checker = planner.checker
    checker.reset(planner.initial)
    rng = np.random.default_rng(0)
    alone = [q for q in rng.uniform(-np.pi, np.pi, (400, 6)) if checker.free(0, q, 0.0, alone=True)]
    through_the_scene = next(
        (a, b) for a, b in zip(alone[::2], alone[1::2], strict=False)
        if not path_valid(checker.world, 0, densify(np.array([a, b]), planner.vmax[0]), 0.0, checker.nobody)
    )
    a, b = through_the_scene
    path = joint_replay._waiting_motion(MotionQuery(checker, 0, a, 0, b[None], planner.vmax[0]))
    assert path is not None  # made, and so not counted as blocked
    np.testing.assert_array_equal(path, densify(np.array([a, b]), planner.vmax[0]))  # at once: no wait
