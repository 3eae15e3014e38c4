"""The untrained ranking baseline: the span proxy of whole sequences."""

from __future__ import annotations

from schemas import Sequence, Task
from services.learning.baseline import span_proxy
from services.planning.warmup import compile_scene


def _seq(*tasks: tuple[str, str]) -> Sequence:
    return Sequence(tasks=tuple(Task(type="pick", object=o, robots=(r,)) for o, r in tasks))


def test_one_robot_doing_both_boxes_spans_longer_than_two_robots_sharing_them() -> None:
    scene = compile_scene()
    alone, shared = span_proxy(scene, [_seq(("a", "vacuum"), ("b", "vacuum")), _seq(("a", "vacuum"), ("b", "gripper"))])
    assert alone > shared > 0.0
    assert span_proxy(scene, [_seq(("a", "vacuum"))]).shape == (1,)
