"""The one place that strings scene → plan → drop → re-plan → store together, in one process.

A job samples configurations from one seed (or starts from stored ones), plans each (up to K plans with
different sequences), drops objects from the best plan at n dropping steps (thesis Algorithm 1), re-plans
every new initial configuration g¹ (up to K plans), and recurses to ``depth`` levels. Planning one
configuration and dropping from one plan are the units of work (``services.pipeline.units``); the workers
run the same units as separate tasks. Everything derives from the job's seed and the ids of what is
stored, and a unit whose rows are stored is not done again, so a killed job re-run with the same arguments
finishes without duplicates.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from schemas.records import ConfigurationRecord
from services.dataset.store import DatasetStore
from services.pipeline.params import GenerateParams, planned_units, subtree_units
from services.pipeline.units import CODE_VERSION, Planned, drop_unit, plan_unit, root_configuration


@dataclass
class GenerateSummary:
    configurations: int = 0
    skipped: int = 0
    plans: int = 0
    valid_plans: int = 0
    drops: int = 0
    infeasible: int = 0
    planning_s: float = 0.0
    simulation_s: float = 0.0
    storage_s: float = 0.0
    wall_s: float = 0.0
    reasons: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Progress:
    """One step of the job, for a progress display."""

    kind: str  # "configuration", "drop", "skip"
    done: int
    total: int
    detail: str = ""


ProgressFn = Callable[[Progress], None]


def generate(params: GenerateParams, store: DatasetStore, progress: ProgressFn | None = None) -> GenerateSummary:
    """Run a generate job into ``store``; resumable and idempotent.

    Progress counts units out of :func:`planned_units`; the units a job will not reach (below a
    configuration without a valid plan, or below an infeasible or missing drop) count as done when that
    becomes known, so ``done`` ends equal to ``total``.
    """
    started = time.perf_counter()
    summary = GenerateSummary()
    total = planned_units(params)
    done = 0

    def report(kind: str, units: int, detail: str) -> None:
        nonlocal done
        done += units
        if progress is not None:
            progress(Progress(kind, done, total, detail))

    for i in range(params.configs):
        frontier = [root_configuration(params, store, i)]
        for level in range(params.depth + 1):
            next_frontier: list[ConfigurationRecord] = []
            for config in frontier:
                planned = plan_unit(params, store, config)
                _add(summary, planned)
                goes_on = planned.best is not None and level < params.depth and params.drops > 0
                unreached = 0 if goes_on or level == params.depth else subtree_units(params, level) - 1
                report("configuration", 1 + unreached, f"level {level}: {config.n_objects} objects")
                if not goes_on or planned.best is None:
                    continue
                dropped = drop_unit(params, store, planned.best, planned.trajectory)
                summary.drops += params.drops - dropped.missing
                summary.infeasible += dropped.infeasible
                summary.simulation_s += dropped.simulation_s
                summary.storage_s += dropped.storage_s
                summary.reasons += dropped.reasons
                lost = params.drops - len(dropped.children)
                if lost:
                    report("skip", lost * subtree_units(params, level + 1), f"level {level}: {lost} drops lost")
                next_frontier += dropped.children
            frontier = next_frontier
    summary.wall_s = time.perf_counter() - started
    return summary


def _add(summary: GenerateSummary, planned: Planned) -> None:
    if planned.new:
        summary.configurations += 1
        summary.plans += planned.plans
        summary.valid_plans += planned.valid
    else:
        summary.skipped += 1
    if planned.reason is not None:
        summary.reasons.append(f"configuration {planned.configuration_id[:12]}: {planned.reason}")
    summary.planning_s += planned.planning_s
    summary.storage_s += planned.storage_s


__all__ = ["CODE_VERSION", "GenerateParams", "GenerateSummary", "Progress", "generate", "planned_units"]
