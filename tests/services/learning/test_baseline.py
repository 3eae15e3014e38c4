"""The untrained ranking baselines: the span proxy and the joint replay of whole sequences."""

from __future__ import annotations

import numpy as np

from schemas import Pose, Sequence, Task
from services.learning.baseline import jspan_proxy, span_proxy, wspan_proxy
from services.learning.joint_replay import JointReplay
from services.planning.warmup import compile_scene


def _seq(*tasks: tuple[str, str]) -> Sequence:
    return Sequence(tasks=tuple(Task(type="pick", object=o, robots=(r,)) for o, r in tasks))


def test_one_robot_doing_both_boxes_spans_longer_than_two_robots_sharing_them() -> None:
    scene = compile_scene()
    alone, shared = span_proxy(scene, [_seq(("a", "vacuum"), ("b", "vacuum")), _seq(("a", "vacuum"), ("b", "gripper"))])
    assert alone > shared > 0.0
    assert span_proxy(scene, [_seq(("a", "vacuum"))]).shape == (1,)


def test_the_joint_baseline_times_what_it_can_and_ranks_the_rest_last() -> None:
    scene = compile_scene()
    seqs = [_seq(("a", "vacuum"), ("b", "vacuum")), _seq(("a", "vacuum"), ("b", "gripper"))]
    replay = JointReplay(scene)
    assert jspan_proxy(scene, seqs).tolist() == [replay.makespan(s) for s in seqs]
    behind = scene.objects[0].model_copy(update={"start": Pose(pos=(-0.4, 0.1, 0.03))})  # out of the gripper's reach
    moved = scene.model_copy(update={"objects": [behind, *scene.objects[1:]]})
    seqs = [_seq(("a", "vacuum"), ("b", "gripper")), _seq(("a", "gripper"), ("b", "vacuum"))]
    timed, failed = jspan_proxy(moved, seqs)
    assert np.isfinite(timed) and timed > 0 and failed == 2.0 * timed
    timed, failed = wspan_proxy(moved, seqs)
    assert timed >= JointReplay(moved).makespan(seqs[0]) and failed == 2.0 * timed
