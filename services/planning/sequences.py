"""The task planner's search space: valid sequences of a scene, random draws and neighbours.

A sequence is a serialized list of tasks; it encodes both the assignment (which robots do each task) and
the priority order. For each pending object the valid task options are a ``pick`` by any robot that
reaches both its start and its goal, and a ``handover`` by any ordered pair (R1 reaches the start, R2 the
goal). An object held at the start must be carried on by its holder (a pick by it, or a handover with it
as R1).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from retamp.errors import InvalidInputError
from schemas import SceneConfig, Sequence, Task

PICK_PREFERENCE = 0.85
DONE_POSITION_TOL = 0.01
"""An object within this distance (m) and angle (rad) of its goal pose is already done."""
DONE_ANGLE_TOL = 0.05


@dataclass(frozen=True)
class Reach:
    """Which robots reach an object's start and its goal."""

    start: frozenset[str]
    goal: frozenset[str]


def is_done(scene: SceneConfig, object_id: str) -> bool:
    """Whether an object already rests at its goal pose (so no task is needed for it)."""
    obj = scene.object(object_id)
    if obj.held_by is not None:
        return False
    gap = math.dist(obj.start.pos, obj.goal.pos)
    angle = 2.0 * math.acos(min(1.0, abs(float(np.dot(obj.start.quat, obj.goal.quat)))))
    return gap <= DONE_POSITION_TOL and angle <= DONE_ANGLE_TOL


def pending_objects(scene: SceneConfig) -> list[str]:
    """Objects that still need a task, in scene order."""
    return [o.id for o in scene.objects if not is_done(scene, o.id)]


def task_options(scene: SceneConfig, reach: Mapping[str, Reach], object_id: str) -> list[Task]:
    """Every valid task for one object, picks first, in a stable order."""
    robots = [r.id for r in scene.robots]
    r_start, r_goal = reach[object_id].start, reach[object_id].goal
    holder = scene.object(object_id).held_by
    firsts = [holder] if holder is not None else [r for r in robots if r in r_start]
    picks = [Task(type="pick", robots=(r,), object=object_id) for r in firsts if r in r_goal]
    handovers = [
        Task(type="handover", robots=(a, b), object=object_id)
        for a in firsts
        for b in robots
        if b != a and b in r_goal
    ]
    return picks + handovers


class SequenceSpace:
    """The valid sequences of a scene, with counting, enumeration, random draws and neighbours.

    ``allow`` filters task options further (e.g. handovers whose second robot cannot set the object down).
    """

    def __init__(
        self,
        scene: SceneConfig,
        reach: Mapping[str, Reach],
        handovers: bool = True,
        allow: Callable[[Task], bool] | None = None,
    ) -> None:
        self.scene = scene
        self.objects = pending_objects(scene)
        if not self.objects:
            raise InvalidInputError("every object is already at its goal: the scene has no task to plan")
        self.options: dict[str, list[Task]] = {}
        for oid in self.objects:
            opts = task_options(scene, reach, oid)
            if not handovers:
                opts = [t for t in opts if t.type == "pick"]
            if allow is not None:
                opts = [t for t in opts if allow(t)]
            if not opts:
                raise InvalidInputError(
                    f"object {oid!r}: no robot or pair of robots reaches both its start and its goal"
                )
            self.options[oid] = opts

    def count(self) -> int:
        n = math.factorial(len(self.objects))
        for oid in self.objects:
            n *= len(self.options[oid])
        return n

    def enumerate(self) -> Iterator[Sequence]:
        """Every valid sequence, orders outermost, deterministic."""
        for order in itertools.permutations(self.objects):
            for choice in itertools.product(*(self.options[o] for o in order)):
                yield Sequence(tasks=tuple(choice))

    def random(self, rng: np.random.Generator) -> Sequence:
        """A random order with a random option per task; a pick is drawn with probability
        :data:`PICK_PREFERENCE` where there is one, since handovers are slower and succeed less often."""
        order = list(self.objects)
        rng.shuffle(order)
        tasks = []
        for o in order:
            picks = [t for t in self.options[o] if t.type == "pick"]
            pool = picks if picks and rng.random() < PICK_PREFERENCE else self.options[o]
            tasks.append(pool[int(rng.integers(len(pool)))])
        return Sequence(tasks=tuple(tasks))

    def neighbours(self, seq: Sequence) -> list[Sequence]:
        """Reassign one task, swap two tasks, or switch one task between pick and handover."""
        out: list[Sequence] = []
        tasks = list(seq.tasks)
        for i, task in enumerate(tasks):
            for alt in self.options[task.object]:
                if alt != task:
                    out.append(Sequence(tasks=(*tasks[:i], alt, *tasks[i + 1 :])))
        for i, j in itertools.combinations(range(len(tasks)), 2):
            swapped = list(tasks)
            swapped[i], swapped[j] = swapped[j], swapped[i]
            out.append(Sequence(tasks=tuple(swapped)))
        return out


def first_difference(a: Sequence, b: Sequence) -> int:
    """Index of the first task where two sequences differ (their common prefix length)."""
    for i, (x, y) in enumerate(zip(a.tasks, b.tasks, strict=False)):
        if x != y:
            return i
    return min(len(a.tasks), len(b.tasks))
