"""Candidates: indexing the sequence space agrees with its enumeration; samples are distinct and ordered."""

from __future__ import annotations

import numpy as np

from schemas import SceneConfig
from services.learning.candidates import sample_candidates, sequence_at
from services.planning.sequences import Reach, SequenceSpace
from tests.services.dataset import factory as f


def _space() -> SequenceSpace:
    scene: SceneConfig = f.scene(robots=3, objects=3)
    everyone = frozenset(r.id for r in scene.robots)
    return SequenceSpace(scene, {o.id: Reach(everyone, everyone) for o in scene.objects})


def test_sequence_at_walks_the_enumeration_order() -> None:
    space = _space()
    listed = list(space.enumerate())
    assert len(listed) == space.count() == 6 * 9**3
    for i in np.random.default_rng(0).choice(len(listed), size=200, replace=False):
        assert sequence_at(space, int(i)) == listed[int(i)]


def test_samples_are_distinct_in_enumeration_order_and_seeded() -> None:
    space = _space()
    listed = list(space.enumerate())
    picks = sample_candidates(space, 50, seed=3)
    positions = [listed.index(s) for s in picks]
    assert len(set(picks)) == 50 and positions == sorted(positions)
    assert sample_candidates(space, 50, seed=3) == picks
    assert sample_candidates(space, 50, seed=4) != picks
    assert len(sample_candidates(space, 10_00, seed=0)) == 1000


def test_a_held_object_must_be_moved_by_its_holder() -> None:
    import pytest

    from retamp.errors import InvalidInputError
    from schemas import Sequence, Task
    from services.learning.candidates import check_covers, held_objects

    scene: SceneConfig = f.scene(robots=2, objects=1)
    held = scene.model_copy(update={"objects": [scene.objects[0].model_copy(update={"held_by": "r1"})]})
    assert held_objects(scene) == {} and held_objects(held) == {"b0": "r1"}
    by_r0 = Sequence(tasks=[Task(type="pick", robots=("r0",), object="b0")])
    check_covers(scene, by_r0)
    with pytest.raises(InvalidInputError, match="held by 'r1', so its task must start with 'r1'"):
        check_covers(held, by_r0)
    check_covers(held, Sequence(tasks=[Task(type="pick", robots=("r1",), object="b0")]), {"b0"}, {"b0": "r1"})
