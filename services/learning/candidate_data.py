"""Ranking training data: many planned candidates per configuration.

A ranker orders the sequences of *one* configuration, so it learns from configurations with many planned
sequences each. The generate pipeline's search stores the few plans it finds on its way to a good one
(pruned sequences are not stored); this builder instead samples configurations of a family, draws up to
``candidates`` sequences of each uniformly from its sequence space (the same draw the evaluation makes)
and plans every one with the task planner (validated against MuJoCo), storing every attempt as a plan of
the configuration. Scenes come from seeds below :data:`TRAIN_SEED_BASE` offsets that the evaluation's
held-out seeds never reach. A configuration whose plans of this seed are stored is skipped, so a killed
run re-run with the same arguments goes on where it stopped.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from sqlalchemy import select

from retamp.errors import InvalidInputError, RetampError
from schemas import FAMILIES
from schemas.records import ConfigurationRecord, PlanRecord
from services.dataset.store import DatasetStore, PlanEntry
from services.dataset.tables import table_of
from services.learning.candidates import MAX_CANDIDATES, sample_candidates
from services.pipeline.units import CODE_VERSION
from services.planning.registry import DEFAULT_PLANNER, get_planner
from services.planning.sequences import pending_objects
from services.planning.task_plan import TaskPlanner
from services.planning.warmup import ensure_compiled
from services.scenes.sampling import sample

TRAIN_SEED_BASE = 500_000_000
"""Scene seeds are ``TRAIN_SEED_BASE + seed * 100_000 + i`` (the evaluation's start at 900 000 000)."""


@dataclass(frozen=True)
class CandidateDataParams:
    family: str
    configs: int
    candidates: int = 30
    seed: int = 0
    sequence_budget_s: float = 5.0
    """Time limit of planning one candidate; an attempt over it is stored as aborted."""
    planner: str = DEFAULT_PLANNER
    max_wall_s: float | None = None
    """No configuration is started after this much wall time (None: no limit)."""

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise InvalidInputError(f"unknown family {self.family!r}; known: {', '.join(FAMILIES)}")
        if not 1 <= self.configs <= 100_000:
            raise InvalidInputError(f"configs is {self.configs}; allowed range is [1, 100000]")
        if not 2 <= self.candidates <= MAX_CANDIDATES:
            raise InvalidInputError(f"candidates is {self.candidates}; allowed range is [2, {MAX_CANDIDATES}]")
        if not 0 <= self.seed < 1000:
            raise InvalidInputError(f"seed is {self.seed}; allowed range is [0, 1000)")
        if not 0.0 < self.sequence_budget_s <= 600.0:
            raise InvalidInputError(f"sequence_budget_s is {self.sequence_budget_s}; allowed range is (0, 600]")

    def scene_seed(self, index: int) -> int:
        return TRAIN_SEED_BASE + self.seed * 100_000 + index


@dataclass
class CandidateDataSummary:
    configurations: int = 0
    skipped: int = 0
    """Configurations not planned: stored before, unsampleable, or with fewer than two sequences."""
    attempts: int = 0
    successes: int = 0
    planning_s: float = 0.0
    wall_s: float = 0.0
    reasons: list[str] = field(default_factory=list)


ProgressFn = Callable[[int, int, str], None]


def _stored(store: DatasetStore, configuration_id: str, seed: int) -> bool:
    table = table_of(PlanRecord)
    stmt = select(table.c.plan_id).where(table.c.configuration_id == configuration_id, table.c.seed == seed).limit(1)
    return bool(store.index.rows(stmt))


def plan_configuration(
    store: DatasetStore, config: ConfigurationRecord, params: CandidateDataParams, plan_seed: int
) -> tuple[int, int, float]:
    """Plan the drawn candidates of one configuration and store them in one unit; (attempts, successes, s)."""
    scene = config.scene_config()
    setup = get_planner(params.planner, scene, plan_seed)
    planner = TaskPlanner(scene, setup.motion, setup.checker)
    space = planner.sequence_space()
    if space.count() < 2:
        return 0, 0, 0.0
    entries: list[PlanEntry] = []
    spent = 0.0
    for seq in sample_candidates(space, params.candidates, plan_seed):
        t0 = time.perf_counter()
        outcome = planner.plan(seq, deadline=t0 + params.sequence_budget_s)
        elapsed = time.perf_counter() - t0
        spent += elapsed
        status = "success" if outcome.valid else "aborted" if outcome.aborted else "failed"
        record = PlanRecord.for_sequence(
            config, seq, seed=plan_seed, code_version=CODE_VERSION, status=status,  # type: ignore[arg-type]
            planning_time_s=elapsed, makespan=outcome.makespan if outcome.valid else None,
            failure_reason=outcome.reason,
        )
        last = planner.last
        if outcome.valid and last is not None:
            entries.append(PlanEntry(record, last.trajectory, last.plan))
        else:
            entries.append(PlanEntry(record))
    store.write_unit([config], entries)
    return len(entries), sum(e.trajectory is not None for e in entries), spent


def build(store: DatasetStore, params: CandidateDataParams, progress: ProgressFn | None = None) -> CandidateDataSummary:
    """Sample ``params.configs`` configurations and plan up to ``params.candidates`` sequences of each."""
    started = time.perf_counter()
    ensure_compiled()
    summary = CandidateDataSummary()
    for i in range(params.configs):
        if params.max_wall_s is not None and time.perf_counter() - started > params.max_wall_s:
            summary.reasons.append(f"stopped after {i} configurations: max_wall_s {params.max_wall_s} spent")
            break
        seed = params.scene_seed(i)
        detail = f"configuration {i + 1}/{params.configs}"
        try:
            scene = sample(params.family, seed)
        except RetampError as exc:
            summary.skipped += 1
            summary.reasons.append(f"seed {seed}: {exc}")
            if progress is not None:
                progress(i + 1, params.configs, f"{detail}: not sampled")
            continue
        config = ConfigurationRecord.from_scene(scene)
        if not pending_objects(scene) or _stored(store, config.configuration_id, seed):
            summary.skipped += 1
            if progress is not None:
                progress(i + 1, params.configs, f"{detail}: skipped")
            continue
        attempts, successes, spent = plan_configuration(store, config, params, seed)
        if attempts == 0:
            summary.skipped += 1
        else:
            summary.configurations += 1
        summary.attempts += attempts
        summary.successes += successes
        summary.planning_s += spent
        if progress is not None:
            progress(i + 1, params.configs, f"{detail}: {successes}/{attempts} planned in {spent:.1f} s")
    summary.wall_s = time.perf_counter() - started
    return summary

