"""Tasks and sequences."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from schemas import Sequence, Task
from tests.conftest import one_arm_scene


def test_pick_takes_one_robot_and_handover_two_distinct() -> None:
    Task(type="pick", robots=("r0",), object="b0")
    Task(type="handover", robots=("r0", "r1"), object="b0")
    with pytest.raises(ValidationError, match="exactly one robot"):
        Task(type="pick", robots=("r0", "r1"), object="b0")
    with pytest.raises(ValidationError, match="two different robots"):
        Task(type="handover", robots=("r0", "r0"), object="b0")
    with pytest.raises(ValidationError, match="'pick' or 'handover'"):
        Task.model_validate({"type": "throw", "robots": ["r0"], "object": "b0"})


def test_sequence_has_one_task_per_object_and_must_fit_the_scene() -> None:
    with pytest.raises(ValidationError, match="appears in two tasks"):
        Sequence(tasks=[Task(type="pick", robots=("r0",), object="b0")] * 2)
    seq = Sequence(tasks=[Task(type="pick", robots=("r1",), object="b0")])
    with pytest.raises(ValueError, match="robot 'r1' is not in the scene"):
        seq.check_fits(one_arm_scene())
    Sequence(tasks=[Task(type="pick", robots=("r0",), object="b0")]).check_fits(one_arm_scene())
