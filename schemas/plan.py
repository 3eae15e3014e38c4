"""Plans: per robot, timed actions on the integer time grid; and the summary of one planning attempt."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from schemas.geometry import Frozen
from schemas.task import Sequence

ActionKind = Literal["move", "wait", "grasp", "release", "home"]
ACTION_KINDS: tuple[str, ...] = ("move", "wait", "grasp", "release", "home")
PlanStatus = Literal["success", "failed", "aborted"]


class Action(Frozen):
    """One timed action of one robot: steps ``t_start`` (inclusive) to ``t_end`` (exclusive)."""

    kind: ActionKind
    t_start: int = Field(ge=0)
    t_end: int = Field(ge=0)
    object: str | None = None
    task: int | None = Field(default=None, ge=0, description="index of the task in the sequence")
    label: str = Field(default="", max_length=64, description="e.g. approach, descend, lift, carry, retreat")

    @model_validator(mode="after")
    def _ordered(self) -> Action:
        if self.t_end < self.t_start:
            raise ValueError(f"action ends at step {self.t_end} before it starts at {self.t_start}")
        return self


class RobotPlan(Frozen):
    """The actions of one robot in time order."""

    robot: str
    actions: list[Action] = Field(default_factory=list)

    @property
    def end(self) -> int:
        return self.actions[-1].t_end if self.actions else 0


class Plan(Frozen):
    """A complete motion plan for a sequence: makespan = steps until the last robot is home."""

    sequence: Sequence
    robots: list[RobotPlan]
    makespan: int = Field(ge=0)


class PlanSummary(Frozen):
    """The record of one planning attempt, successful or not."""

    sequence: Sequence
    status: PlanStatus
    valid: bool
    makespan: int | None = None
    compute_s: float = Field(ge=0.0, description="compute time of this attempt")
    cumulative_s: float = Field(ge=0.0, description="compute time since the search started")
    failure_reason: str | None = None
    lower_bound: float | None = None
