"""The one place that strings scene → plan → drop → re-plan → store together.

A job samples configurations from one seed, plans each (up to K plans with different sequences), drops
objects from the best plan at n dropping steps (thesis Algorithm 1), re-plans every new initial
configuration g¹ (up to K plans), and recurses to ``depth`` levels. Each configuration with its plans is one
unit of work, stored atomically (one closed Parquet file, then one index transaction). Everything is
derived from the job's seed, and a unit whose configuration is already in the index is not planned again,
so a killed job re-run with the same arguments finishes without duplicates.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from retamp import __version__
from retamp.errors import InvalidInputError
from schemas import FAMILIES, SceneConfig
from schemas.records import ConfigurationRecord, PlanRecord, sha256_hex
from schemas.trajectory import Trajectory
from services.dataset.store import DatasetStore, PlanEntry
from services.planning.plan_scene import plan_scene
from services.planning.registry import DEFAULT_PLANNER
from services.scenes.sampling import sample
from services.simulation.drops import choose_drop_steps, drops

CODE_VERSION = f"retamp-{__version__}"


@dataclass(frozen=True)
class GenerateParams:
    """What a generate job does; every random choice derives from ``seed``."""

    family: str
    configs: int = 1
    drops: int = 1
    plans: int = 10
    depth: int = 1
    seed: int = 0
    budget_s: float = 10.0
    """Compute budget of each sequence search (one configuration)."""
    planner: str = DEFAULT_PLANNER
    robots: int | None = None
    objects: int | None = None

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise InvalidInputError(f"unknown family {self.family!r}; known: {', '.join(FAMILIES)}")
        limits = {"configs": (1, 100_000), "drops": (0, 1000), "plans": (1, 1000), "depth": (0, 5)}
        for name, (lo, hi) in limits.items():
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise InvalidInputError(f"{name} is {value}; allowed range is [{lo}, {hi}]")
        if not 0 <= self.seed < 2**63:
            raise InvalidInputError(f"seed is {self.seed}; allowed range is [0, 2**63)")
        if not 0.0 < self.budget_s <= 3600.0:
            raise InvalidInputError(f"budget_s is {self.budget_s}; allowed range is (0, 3600] s")

    def unit_seed(self, *path: object) -> int:
        """A seed for one unit of work, from the job seed and the unit's place in the job."""
        return int(sha256_hex("unit", self.seed, *path)[:15], 16)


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


@dataclass(frozen=True)
class _Unit:
    """A configuration to plan: where it comes from in the job and what it starts from."""

    scene: SceneConfig
    path: tuple[object, ...]
    parent_plan_id: str | None = None
    drop_step: int | None = None
    drop_offset: int = 0
    """Steps of the full plan before this configuration (the sum of the drop steps above it)."""


def planned_units(params: GenerateParams) -> int:
    """How many configurations a job plans at most (originals and every g¹ of every level)."""
    per_original = sum(params.drops**d for d in range(params.depth + 1))
    return params.configs * per_original


def generate(params: GenerateParams, store: DatasetStore, progress: ProgressFn | None = None) -> GenerateSummary:
    """Run a generate job into ``store``; resumable and idempotent."""
    started = time.perf_counter()
    summary = GenerateSummary()
    total = planned_units(params)
    done = 0

    def report(kind: str, detail: str) -> None:
        if progress is not None:
            progress(Progress(kind, done, total, detail))

    overrides = {k: v for k, v in (("robots", params.robots), ("objects", params.objects)) if v is not None}
    for i in range(params.configs):
        scene = sample(params.family, params.unit_seed("config", i), **overrides)
        frontier = [_Unit(scene=scene, path=("config", i))]
        for level in range(params.depth + 1):
            next_frontier: list[_Unit] = []
            for unit in frontier:
                best = _plan_unit(params, store, unit, summary)
                done += 1
                report("configuration", f"level {level}: {len(unit.scene.objects)} objects")
                if best is None or level == params.depth or params.drops == 0:
                    continue
                next_frontier += _drop_unit(params, store, unit, best, summary)
            frontier = next_frontier
    summary.wall_s = time.perf_counter() - started
    return summary


def _plan_unit(
    params: GenerateParams, store: DatasetStore, unit: _Unit, summary: GenerateSummary
) -> tuple[PlanRecord, Trajectory] | None:
    """Plan one configuration (or find it already stored) and return its best plan with its trajectory."""
    config = ConfigurationRecord.from_scene(unit.scene, unit.parent_plan_id, unit.drop_step)
    if store.index.existing(ConfigurationRecord, [config.configuration_id]):
        summary.skipped += 1
        return _best_stored(store, config.configuration_id)
    summary.configurations += 1
    seed = params.unit_seed(*unit.path, "plan")
    entries: list[PlanEntry] = []
    t0 = time.perf_counter()
    for attempt in plan_scene(unit.scene, None, "greedy", params.budget_s, params.plans, seed % 2**31, params.planner):
        s = attempt.summary
        if s.status == "aborted" and s.failure_reason and s.failure_reason.startswith("pruned"):
            continue
        planned = attempt.planned
        record = PlanRecord.for_sequence(
            config,
            s.sequence,
            seed=seed,
            code_version=CODE_VERSION,
            status=s.status,
            planning_time_s=s.compute_s,
            makespan=s.makespan if s.valid else None,
            full_makespan=(s.makespan + unit.drop_offset) if s.valid and s.makespan is not None else None,
            failure_reason=s.failure_reason,
        )
        if any(e.record.plan_id == record.plan_id for e in entries):
            continue
        if planned is not None and s.valid:
            entries.append(PlanEntry(record, planned.trajectory, planned.plan))
        else:
            entries.append(PlanEntry(record))
    summary.planning_s += time.perf_counter() - t0
    t1 = time.perf_counter()
    store.write_unit([config], entries)
    summary.storage_s += time.perf_counter() - t1
    summary.plans += len(entries)
    valid = [e for e in entries if e.trajectory is not None and e.record.makespan is not None]
    summary.valid_plans += len(valid)
    if not valid:
        return None
    best = min(valid, key=lambda e: e.record.makespan or 0)
    assert best.trajectory is not None
    return best.record, best.trajectory


def _best_stored(store: DatasetStore, configuration_id: str) -> tuple[PlanRecord, Trajectory] | None:
    from schemas.records import PlanFilter

    plans = store.list_plans(PlanFilter(configuration_id=configuration_id, status="success"), limit=1000)
    valid = [p for p in plans if p.makespan is not None and p.file is not None]
    if not valid:
        return None
    best = min(valid, key=lambda p: (p.makespan, p.plan_id))
    return best, store.read_trajectory(best.plan_id)


def _drop_unit(
    params: GenerateParams,
    store: DatasetStore,
    unit: _Unit,
    best: tuple[PlanRecord, Trajectory],
    summary: GenerateSummary,
) -> list[_Unit]:
    """Drop objects from the best plan at ``params.drops`` steps; the feasible g¹ become new units."""
    record, trajectory = best
    rng = np.random.default_rng(params.unit_seed(*unit.path, "drops"))
    steps = choose_drop_steps(trajectory, params.drops, rng)
    t0 = time.perf_counter()
    results = drops(unit.scene, trajectory, steps, rng)
    summary.simulation_s += time.perf_counter() - t0
    summary.drops += len(results)
    out = []
    for j, result in enumerate(results):
        if not result.feasible:
            summary.infeasible += 1
            reason = "; ".join(result.reasons) or "infeasible"
            summary.reasons.append(f"drop at step {result.step}: {reason}")
            config = ConfigurationRecord.from_scene(result.g1, record.plan_id, result.step, infeasible_reason=reason)
            t1 = time.perf_counter()
            store.write_unit([config], [])
            summary.storage_s += time.perf_counter() - t1
            continue
        out.append(
            _Unit(
                scene=result.g1,
                path=(*unit.path, "drop", j),
                parent_plan_id=record.plan_id,
                drop_step=result.step,
                drop_offset=unit.drop_offset + result.step,
            )
        )
    return out
