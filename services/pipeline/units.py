"""The units of work of a generate job: plan one configuration; drop from one plan.

Both are pure functions of the job's parameters and ids in the index, and idempotent: a unit that runs
again finds its rows stored and writes nothing new. The in-process loop (``generate``) and the workers'
tasks call the same functions, so a job gives the same rows wherever it runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from sqlalchemy import select

from retamp import __version__
from retamp.errors import InfeasibleSceneError, InvalidInputError
from schemas.records import ConfigurationRecord, PlanRecord
from schemas.trajectory import Trajectory
from services.dataset.store import DatasetStore, PlanEntry
from services.dataset.tables import table_of
from services.pipeline.params import GenerateParams
from services.planning.plan_scene import plan_scene
from services.planning.sequences import pending_objects
from services.scenes.sampling import sample
from services.simulation.drops import choose_drop_steps, drops

CODE_VERSION = f"retamp-{__version__}"


@dataclass(frozen=True)
class Planned:
    """The outcome of planning one configuration; ``new``: planned now, not found stored."""

    configuration_id: str
    new: bool
    plans: int
    valid: int
    best: PlanRecord | None
    trajectory: Trajectory | None = None
    planning_s: float = 0.0
    storage_s: float = 0.0
    reason: str | None = None
    """Why the configuration has no plans (nothing left to do, or no task any robot can do)."""


@dataclass(frozen=True)
class Dropped:
    """The outcome of dropping from one plan: the feasible g¹ (stored, to be planned next) and the rest."""

    plan_id: str
    children: list[ConfigurationRecord]
    infeasible: int
    missing: int
    """Drops asked for that found no dropping step (the plan holds objects at fewer steps)."""
    new: bool
    simulation_s: float = 0.0
    storage_s: float = 0.0
    reasons: list[str] = field(default_factory=list)


def root_configuration(params: GenerateParams, store: DatasetStore, index: int) -> ConfigurationRecord:
    """The ``index``-th configuration a job starts from: a stored root, or a sample from the job seed."""
    if params.roots:
        return store.get_configuration(params.roots[index])
    overrides = {k: v for k, v in (("robots", params.robots), ("objects", params.objects)) if v is not None}
    scene = sample(params.family, params.unit_seed("config", index), **overrides)
    return ConfigurationRecord.from_scene(scene)


def plan_seed(params: GenerateParams, configuration_id: str) -> int:
    return params.unit_seed(configuration_id, "plan")


def drop_offset(store: DatasetStore, config: ConfigurationRecord) -> int:
    """Steps of the full plan before ``config``: the drop steps of every level above it."""
    if config.parent_plan_id is None or config.drop_step is None:
        return 0
    parent = store.get_plan(config.parent_plan_id)
    above = (parent.full_makespan or 0) - (parent.makespan or 0)
    return above + config.drop_step


def plan_unit(params: GenerateParams, store: DatasetStore, config: ConfigurationRecord) -> Planned:
    """Plan one configuration (up to ``params.plans`` sequences) and store it with its plans in one unit.

    A configuration that already has plans of this job's seed is not planned again; its best stored plan
    is returned instead.
    """
    seed = plan_seed(params, config.configuration_id)
    stored = _stored_plans(store, config.configuration_id, seed)
    if stored:
        return _from_stored(store, config.configuration_id, stored)
    offset = drop_offset(store, config)
    scene = config.scene_config()
    if not pending_objects(scene):
        return _unplannable(store, config, "every object is already at its goal")
    entries: list[PlanEntry] = []
    t0 = time.perf_counter()
    try:
        attempts = list(plan_scene(scene, None, "greedy", params.budget_s, params.plans, seed % 2**31, params.planner))
    except (InvalidInputError, InfeasibleSceneError) as exc:
        return _unplannable(store, config, str(exc), time.perf_counter() - t0)
    for attempt in attempts:
        s = attempt.summary
        if s.status == "aborted" and s.failure_reason and s.failure_reason.startswith("pruned"):
            continue
        valid = s.valid and s.makespan is not None
        record = PlanRecord.for_sequence(
            config,
            s.sequence,
            seed=seed,
            code_version=CODE_VERSION,
            status=s.status,
            planning_time_s=s.compute_s,
            makespan=s.makespan if valid else None,
            full_makespan=(s.makespan + offset) if valid and s.makespan is not None else None,
            failure_reason=s.failure_reason,
        )
        if any(e.record.plan_id == record.plan_id for e in entries):
            continue
        planned = attempt.planned
        entries.append(PlanEntry(record, planned.trajectory, planned.plan) if planned and valid else PlanEntry(record))
    planning_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    store.write_unit([config], entries)
    storage_s = time.perf_counter() - t1
    valid_entries = [e for e in entries if e.trajectory is not None and e.record.makespan is not None]
    best = min(valid_entries, key=lambda e: (e.record.makespan or 0, e.record.plan_id), default=None)
    return Planned(
        configuration_id=config.configuration_id,
        new=True,
        plans=len(entries),
        valid=len(valid_entries),
        best=None if best is None else best.record,
        trajectory=None if best is None else best.trajectory,
        planning_s=planning_s,
        storage_s=storage_s,
    )


def drop_unit(
    params: GenerateParams, store: DatasetStore, plan: PlanRecord, trajectory: Trajectory | None = None
) -> Dropped:
    """Drop objects from ``plan`` at ``params.drops`` steps (thesis Algorithm 1) and store every g¹.

    Feasible g¹ are stored as configurations without plans (the next units plan them); infeasible ones
    with their reason. Everything is drawn from the job seed and the plan id, so a rerun stores the same
    configurations.
    """
    traj = trajectory if trajectory is not None else store.read_trajectory(plan.plan_id)
    scene = store.get_configuration(plan.configuration_id).scene_config()
    rng = np.random.default_rng(params.unit_seed(plan.plan_id, "drops"))
    steps = choose_drop_steps(traj, params.drops, rng)
    t0 = time.perf_counter()
    results = drops(scene, traj, steps, rng)
    simulation_s = time.perf_counter() - t0
    records: dict[str, ConfigurationRecord] = {}
    children: list[ConfigurationRecord] = []
    reasons: list[str] = []
    infeasible = 0
    for result in results:
        reason = None
        if not result.feasible:
            infeasible += 1
            reason = "; ".join(result.reasons) or "infeasible"
            reasons.append(f"drop at step {result.step}: {reason}")
        config = ConfigurationRecord.from_scene(result.g1, plan.plan_id, result.step, infeasible_reason=reason)
        if result.feasible and config.configuration_id not in records:
            children.append(config)
        records.setdefault(config.configuration_id, config)
    new = bool(set(records) - store.index.existing(ConfigurationRecord, records))
    t1 = time.perf_counter()
    if records:
        store.write_unit(list(records.values()), [])
    return Dropped(
        plan_id=plan.plan_id,
        children=children,
        infeasible=infeasible,
        missing=params.drops - len(results),
        new=new,
        simulation_s=simulation_s,
        storage_s=time.perf_counter() - t1,
        reasons=reasons,
    )


def _unplannable(store: DatasetStore, config: ConfigurationRecord, reason: str, planning_s: float = 0.0) -> Planned:
    t0 = time.perf_counter()
    store.write_unit([config], [])
    return Planned(
        configuration_id=config.configuration_id, new=True, plans=0, valid=0, best=None, planning_s=planning_s,
        storage_s=time.perf_counter() - t0, reason=reason,
    )


def _stored_plans(store: DatasetStore, configuration_id: str, seed: int) -> list[PlanRecord]:
    table = table_of(PlanRecord)
    stmt = select(table).where(table.c.configuration_id == configuration_id, table.c.seed == seed)
    return store.index.fetch(PlanRecord, stmt)


def _from_stored(store: DatasetStore, configuration_id: str, stored: list[PlanRecord]) -> Planned:
    valid = [p for p in stored if p.status == "success" and p.makespan is not None and p.file is not None]
    best = min(valid, key=lambda p: (p.makespan or 0, p.plan_id), default=None)
    return Planned(configuration_id=configuration_id, new=False, plans=len(stored), valid=len(valid), best=best)
