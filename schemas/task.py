"""Tasks and sequences: the search space of the task planner."""

from __future__ import annotations

from collections.abc import Set as AbstractSet
from typing import Literal

from pydantic import Field, model_validator

from schemas.geometry import Frozen
from schemas.scene import MAX_OBJECTS, SceneConfig

TaskType = Literal["pick", "handover"]
TASK_TYPES: tuple[str, ...] = ("pick", "handover")


class Task(Frozen):
    """Move one object to its goal: by one robot (``pick``) or two (``handover``: first picks, second places)."""

    type: TaskType
    robots: tuple[str] | tuple[str, str]
    object: str = Field(min_length=1)

    @model_validator(mode="after")
    def _robot_count(self) -> Task:
        if self.type == "pick" and len(self.robots) != 1:
            raise ValueError(f"a pick task takes exactly one robot, got {len(self.robots)}")
        if self.type == "handover":
            if len(self.robots) != 2:
                raise ValueError(f"a handover task takes exactly two robots, got {len(self.robots)}")
            if self.robots[0] == self.robots[1]:
                raise ValueError("a handover needs two different robots")
        return self


class Sequence(Frozen):
    """A serialized list of tasks: it encodes both the assignment and the priority order."""

    tasks: tuple[Task, ...] = Field(min_length=1, max_length=MAX_OBJECTS)

    @model_validator(mode="after")
    def _one_task_per_object(self) -> Sequence:
        seen: set[str] = set()
        for t in self.tasks:
            if t.object in seen:
                raise ValueError(f"object {t.object!r} appears in two tasks; one task per object")
            seen.add(t.object)
        return self

    def check_fits(self, scene: SceneConfig) -> None:
        """Raise ``ValueError`` naming what does not fit when the sequence refers to unknown ids."""
        self.check_ids({r.id for r in scene.robots}, {o.id for o in scene.objects})

    def check_ids(self, robots: AbstractSet[str], objects: AbstractSet[str]) -> None:
        """:meth:`check_fits` against a scene's robot and object ids (gathered once for many sequences)."""
        for i, t in enumerate(self.tasks):
            for r in t.robots:
                if r not in robots:
                    raise ValueError(f"task {i}: robot {r!r} is not in the scene; known: {sorted(robots)}")
            if t.object not in objects:
                raise ValueError(f"task {i}: object {t.object!r} is not in the scene; known: {sorted(objects)}")
