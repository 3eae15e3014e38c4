"""Candidate sequences of a configuration: all of them, or a uniform sample in the planner's own order.

The valid sequences come from the task planner's :class:`SequenceSpace` (the same space the search walks).
A sample draws distinct indices of :meth:`SequenceSpace.enumerate`'s order uniformly and keeps them in that
order, which is the "original order" Π_original of thesis §3.2.4.
"""

from __future__ import annotations

import math

import numpy as np

from retamp.errors import InvalidInputError
from schemas import SceneConfig, Sequence
from services.planning.registry import DEFAULT_PLANNER, get_planner
from services.planning.sequences import SequenceSpace, pending_objects
from services.planning.task_plan import TaskPlanner

MAX_CANDIDATES = 1000


def sequence_space(scene: SceneConfig, planner: str = DEFAULT_PLANNER) -> SequenceSpace:
    """The valid sequences of ``scene``, with the reach and handover checks the planner uses."""
    setup = get_planner(planner, scene, 0)
    task_planner = TaskPlanner(scene, setup.motion, setup.checker)
    return task_planner.sequence_space()


def sequence_at(space: SequenceSpace, index: int) -> Sequence:
    """The ``index``-th sequence of ``space.enumerate()`` without walking the ones before it."""
    objects = list(space.objects)
    per_order = math.prod(len(space.options[o]) for o in objects)
    perm_index, choice_index = divmod(index, per_order)
    remaining = list(objects)
    order = []
    for i in range(len(objects), 0, -1):
        pos, perm_index = divmod(perm_index, math.factorial(i - 1))
        order.append(remaining.pop(pos))
    tasks = []
    for o in reversed(order):
        choice_index, pick = divmod(choice_index, len(space.options[o]))
        tasks.append(space.options[o][pick])
    return Sequence(tasks=tuple(reversed(tasks)))


def sample_candidates(space: SequenceSpace, n: int, seed: int = 0) -> list[Sequence]:
    """Every sequence when there are at most ``n``, else ``n`` distinct ones drawn uniformly from ``seed``."""
    if not 1 <= n <= MAX_CANDIDATES:
        raise InvalidInputError(f"candidates is {n}; allowed range is [1, {MAX_CANDIDATES}]")
    count = space.count()
    if count <= n:
        return list(space.enumerate())
    rng = np.random.default_rng(seed)
    picks = sorted(int(i) for i in rng.choice(count, size=n, replace=False))
    return [sequence_at(space, i) for i in picks]


def check_covers(
    scene: SceneConfig, sequence: Sequence, pending: set[str] | None = None, holders: dict[str, str] | None = None
) -> None:
    """A sequence must move exactly the objects not yet at their goal (``pending``, computed when not
    given), each once; an object held at the start (``holders``: object → robot) by the robot holding it."""
    pending = set(pending_objects(scene)) if pending is None else pending
    holders = held_objects(scene) if holders is None else holders
    moved = {t.object for t in sequence.tasks}
    if moved != pending:
        raise InvalidInputError(
            f"it moves {sorted(moved)}; the configuration's objects still to move are {sorted(pending)}"
        )
    for t in sequence.tasks:
        holder = holders.get(t.object)
        if holder is not None and t.robots[0] != holder:
            raise InvalidInputError(
                f"object {t.object!r} is held by {holder!r}, so its task must start with {holder!r}"
            )


def held_objects(scene: SceneConfig) -> dict[str, str]:
    """Objects a robot holds at the start, and which robot."""
    return {o.id: o.held_by for o in scene.objects if o.held_by is not None}
