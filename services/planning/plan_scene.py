"""Plan a scene: one given sequence, or an anytime search over its sequences."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from schemas import SceneConfig, Sequence
from schemas.plan import PlanSummary
from services.planning.registry import DEFAULT_PLANNER, get_planner
from services.planning.search import plan_one, search
from services.planning.task_plan import PlannedSequence, TaskPlanner
from services.planning.warmup import ensure_compiled


@dataclass(frozen=True)
class Attempt:
    """One planned sequence: its summary, and the plan and trajectory when it succeeded."""

    summary: PlanSummary
    planned: PlannedSequence | None
    task_times: tuple[float, ...] = ()
    """Compute time of each task planned in this attempt (a reused prefix adds none)."""


def plan_scene(
    scene: SceneConfig,
    sequence: Sequence | None = None,
    method: str = "greedy",
    budget_s: float = 10.0,
    max_plans: int = 10,
    seed: int = 0,
    planner: str = DEFAULT_PLANNER,
    compile_first: bool = True,
) -> Iterator[Attempt]:
    """Yield every attempt as it is made (anytime); a given ``sequence`` is planned alone.

    With ``compile_first`` the planner's kernels are compiled before the search (once per process), so
    that no budget pays for it.
    """
    if compile_first:
        ensure_compiled()
    setup = get_planner(planner, scene, seed)
    task_planner = TaskPlanner(scene, setup.motion, setup.checker)
    if sequence is not None:
        sequence.check_fits(scene)
        sequences: Iterator[PlanSummary] = iter([plan_one(task_planner, sequence)])
    else:
        space = task_planner.sequence_space()
        sequences = search(space, task_planner, method=method, budget_s=budget_s, max_plans=max_plans, seed=seed)
    for summary in sequences:
        planned = task_planner.last if summary.status == "success" else None
        yield Attempt(summary=summary, planned=planned, task_times=tuple(task_planner.task_times))
        task_planner.task_times.clear()

