"""The ranking experiment of thesis §3.2.4 on held-out configurations, measured as ranking.

Per configuration (sampled from seeds the training data never used, and checked absent from the index),
the candidates are drawn once; a configuration whose first repeat plans fewer than ``min_valid`` of them
is replaced by the next one drawn (ρ over two or three plans measures nothing) and reported as skipped;
each repeat plans every candidate once, from scratch (no prefix shared with another candidate, a
per-sequence time limit), with a motion-planner seed of its own. The predicted, original and random orders
are then replayed over that repeat's outcomes: each order is the same planner run on the same sequences,
visited in another order, so the three Makespan–Time curves of a repeat differ only by the order (a paired
comparison). Random orders are drawn per repeat.

Per configuration and model (and the untrained baselines, :mod:`services.learning.baseline`):
Spearman ρ and Kendall τ-b between the predicted makespans and the planned ones (the median over repeats
of each candidate's valid plans; candidates never planned are left out), top-1 regret (the planned
makespan of the predicted-best candidate over the best), and per order the time-to-best: compute time
until a plan within 1 % of the repeat's best makespan is found.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from retamp.errors import InvalidInputError, RetampError
from schemas import SceneConfig, Sequence
from schemas.records import ConfigurationRecord, ModelRecord
from services.dataset.store import DatasetStore
from services.learning.baseline import BASELINE, BASELINES
from services.learning.candidates import sample_candidates, sequence_space
from services.learning.rank_metrics import kendall, spearman, time_to_best, top1_regret
from services.learning.ranking import Ranker
from services.planning.registry import DEFAULT_PLANNER, get_planner
from services.planning.task_plan import TaskPlanner
from services.planning.warmup import ensure_compiled
from services.scenes.sampling import sample

if TYPE_CHECKING:
    from services.learning.eval_checkpoint import Checkpoint

ORDERS = ("predicted", "original", "random")
HELD_OUT_SEED_BASE = 900_000_000
"""Evaluation scenes come from seeds ``base + i``; generate jobs derive theirs from sha256 hashes."""
MAX_SAMPLE_TRIES = 20
ORACLE = "oracle"
"""The name of the reference order no ranker can know in advance: per repeat, the candidates by their median
planned makespan over the other repeats (never planned there: last). It says how much sooner than random
order the best plan can be found at all, given the planner's scatter between repeats."""


@dataclass(frozen=True)
class EvalParams:
    family: str
    configs: int = 5
    candidates: int = 100
    repeats: int = 10
    seed: int = 0
    sequence_budget_s: float = 5.0
    """Time limit of planning one candidate (an attempt over it is aborted and counts its time)."""
    planner: str = DEFAULT_PLANNER
    min_valid: int = 5
    """Fewest candidates the first repeat must plan validly for a configuration to count."""
    workers: int = 1
    """Processes planning scenes side by side; the result is the same for any number of them."""

    def __post_init__(self) -> None:
        limits = {"configs": (1, 1000), "candidates": (2, 1000), "repeats": (1, 100), "min_valid": (0, 1000),
                  "workers": (1, 64)}
        for name, (lo, hi) in limits.items():
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise InvalidInputError(f"{name} is {value}; allowed range is [{lo}, {hi}]")
        if not 0.0 < self.sequence_budget_s <= 600.0:
            raise InvalidInputError(f"sequence_budget_s is {self.sequence_budget_s}; allowed range is (0, 600]")
        if self.min_valid > self.candidates:
            raise InvalidInputError(
                f"min_valid is {self.min_valid}; it cannot exceed candidates ({self.candidates})"
            )


@dataclass(frozen=True)
class Attempt:
    makespan: int | None
    compute_s: float


@dataclass
class ConfigurationRun:
    """Everything planned and predicted for one held-out configuration."""

    scene: SceneConfig
    candidates: list[Sequence]
    space_size: int
    attempts: list[list[Attempt]]
    """``attempts[repeat][candidate]``."""
    predictions: dict[str, np.ndarray]
    """Model version → predicted makespan per candidate."""
    random_orders: list[np.ndarray]
    planning_s: float = 0.0

    def planned(self) -> np.ndarray:
        """Per candidate, the median of its valid makespans over repeats (NaN when never valid)."""
        return _median_makespans(self.attempts, len(self.candidates))

    def repeatability(self) -> float:
        """How well one repeat's makespans rank the candidates by the others': the median over repeats of ρ
        between a repeat's valid makespans and the median of the other repeats' (NaN with one repeat). A
        model is compared with the median over all repeats, so this says how much of a low ρ is the planner's
        own scatter rather than the model."""
        if len(self.attempts) < 2:
            return math.nan
        n = len(self.candidates)
        rhos = []
        for r in range(len(self.attempts)):
            mine = _median_makespans(self.attempts[r : r + 1], n)
            others = _median_makespans(self.attempts[:r] + self.attempts[r + 1 :], n)
            both = ~np.isnan(mine) & ~np.isnan(others)
            if both.sum() >= 3 and not math.isnan(rho := spearman(mine[both], others[both])):
                rhos.append(rho)
        return float(np.median(rhos)) if rhos else math.nan

    def oracle_order(self, repeat: int) -> np.ndarray:
        """The candidates by their median makespan over every repeat but ``repeat`` (with one repeat there is
        nothing to know: the original order); a candidate never planned there comes last."""
        others = _median_makespans(self.attempts[:repeat] + self.attempts[repeat + 1 :], len(self.candidates))
        return np.argsort(others, kind="stable")

    def order(self, name: str, repeat: int, version: str | None = None) -> np.ndarray:
        if name == "predicted":
            assert version is not None
            if version == ORACLE:
                return self.oracle_order(repeat)
            return np.argsort(self.predictions[version], kind="stable")
        if name == "original":
            return np.arange(len(self.candidates))
        return self.random_orders[repeat]

    def curve(self, name: str, repeat: int, version: str | None = None) -> tuple[list[float], list[float | None]]:
        """Cumulative compute time (s) and makespan (None: failed) of each attempt in that order."""
        total = 0.0
        times: list[float] = []
        makespans: list[float | None] = []
        for i in self.order(name, repeat, version):
            a = self.attempts[repeat][int(i)]
            total += a.compute_s
            times.append(total)
            makespans.append(a.makespan)
        return times, makespans

    def best_of(self, repeat: int) -> int | None:
        valid = [a.makespan for a in self.attempts[repeat] if a.makespan is not None]
        return min(valid) if valid else None

    def metrics(self, version: str) -> dict[str, Any]:
        planned = self.planned()
        known = ~np.isnan(planned)
        pred = planned if version == ORACLE else self.predictions[version]  # the oracle's ρ and τ are 1
        out: dict[str, Any] = {
            "candidates": len(self.candidates),
            "planned_candidates": int(known.sum()),
            "spearman": spearman(pred[known], planned[known]) if known.sum() >= 3 else math.nan,
            "kendall": kendall(pred[known], planned[known]) if known.sum() >= 3 else math.nan,
            "top1_regret": top1_regret(pred[known], planned[known]) if known.any() else math.nan,
        }
        for name in ORDERS:
            ttb = []
            for r in range(len(self.attempts)):
                best = self.best_of(r)
                if best is None:
                    continue
                visited = [self.attempts[r][int(i)] for i in self.order(name, r, version)]
                times = [a.compute_s for a in visited]
                makespans = [a.makespan for a in visited]
                found = time_to_best(makespans, times, float(best))
                if found is not None:
                    ttb.append(found)
            out[f"time_to_best_s_{name}"] = float(np.median(ttb)) if ttb else math.nan
        pr, rn = out["time_to_best_s_predicted"], out["time_to_best_s_random"]
        out["speedup_vs_random"] = rn / pr if pr and not math.isnan(pr) and not math.isnan(rn) else math.nan
        return out


def _median_makespans(attempts: list[list[Attempt]], n: int) -> np.ndarray:
    """Per candidate, the median of its valid makespans over the given repeats (NaN when never valid)."""
    out = np.full(n, np.nan)
    for i in range(n):
        values = [float(m) for a in attempts if (m := a[i].makespan) is not None]
        if values:
            out[i] = float(np.median(values))
    return out


ProgressFn = Callable[[int, int, str], None]


@dataclass(frozen=True)
class Skipped:
    """A held-out configuration left out because too few of its candidates could be planned."""

    seed: int
    space_size: int
    candidates: int
    valid: int


@dataclass
class Evaluation:
    runs: list[ConfigurationRun]
    skipped: list[Skipped]


def held_out_scenes(store: DatasetStore, params: EvalParams) -> Iterator[SceneConfig]:
    """Feasible scenes of the family that the index does not hold, in seed order; at most
    ``configs × MAX_SAMPLE_TRIES`` seeds are tried."""
    for i in range(params.configs * MAX_SAMPLE_TRIES):
        seed = HELD_OUT_SEED_BASE + params.seed * 10_000 + i
        try:
            scene = sample(params.family, seed)
        except RetampError:
            continue
        if store.index.existing(ConfigurationRecord, [scene.content_hash()]):
            continue
        yield scene


def plan_candidates(
    scene: SceneConfig, candidates: list[Sequence], repeat: int, params: EvalParams,
    progress: Callable[[], None] | None = None,
) -> list[Attempt]:
    """Plan every candidate once from scratch with the repeat's planner seed."""
    setup = get_planner(params.planner, scene, params.seed * 1000 + repeat)
    out = []
    for seq in candidates:
        planner = TaskPlanner(scene, setup.motion, setup.checker)
        t0 = time.perf_counter()
        outcome = planner.plan(seq, deadline=t0 + params.sequence_budget_s)
        elapsed = time.perf_counter() - t0
        out.append(Attempt(outcome.makespan if outcome.valid else None, elapsed))
        if progress is not None:
            progress()
    return out


@dataclass(frozen=True)
class SceneJob:
    """One held-out scene to plan: ``index`` is its place in the held-out order (it seeds the candidate draw)."""

    index: int
    scene: SceneConfig
    params: EvalParams


@dataclass
class SceneOutcome:
    job: SceneJob
    candidates: list[Sequence]
    space_size: int
    attempts: list[list[Attempt]]
    planning_s: float
    skipped: Skipped | None = None


def plan_scene(job: SceneJob, tick: Callable[[], None] | None = None) -> SceneOutcome:
    """Draw the scene's candidates and plan them ``repeats`` times; stop after the first repeat when it plans
    fewer than ``min_valid`` validly (the outcome says it was skipped). ``tick`` is called per attempt."""
    params, scene = job.params, job.scene
    t0 = time.perf_counter()
    space = sequence_space(scene, params.planner)
    candidates = sample_candidates(space, params.candidates, params.seed + job.index)
    attempts: list[list[Attempt]] = []
    for r in range(params.repeats):
        attempts.append(plan_candidates(scene, candidates, r, params, tick))
        if r == 0 and (valid := sum(a.makespan is not None for a in attempts[0])) < params.min_valid:
            skipped = Skipped(int(scene.seed or 0), space.count(), len(candidates), valid)
            return SceneOutcome(job, candidates, space.count(), attempts, time.perf_counter() - t0, skipped)
    return SceneOutcome(job, candidates, space.count(), attempts, time.perf_counter() - t0)


_ticks: Any = None
"""In a worker process: the queue its attempts are counted on."""


def _init_worker(ticks: Any) -> None:
    global _ticks
    _ticks = ticks
    ensure_compiled()


def _plan_in_worker(job: SceneJob) -> SceneOutcome:
    return plan_scene(job, lambda: _ticks.put(1))


def _outcomes(
    jobs: Iterator[SceneJob], workers: int, tick: Callable[[], None]
) -> Iterator[SceneOutcome]:
    """Each job's outcome, in job order. With several workers, up to ``workers`` scenes are planned at once
    in processes of their own (each attempt still runs on one core, so its compute time means the same);
    a free worker takes the next job while an earlier one still runs (at most ``2 × workers`` outcomes wait
    to be taken), and whatever is still running when the caller stops is killed."""
    if workers == 1:
        ensure_compiled()
        for job in jobs:
            yield plan_scene(job, tick)
        return
    import multiprocessing
    import queue as queue_module
    from collections import deque

    ctx = multiprocessing.get_context("spawn")
    ticks = ctx.Queue()
    pool = ctx.Pool(workers, initializer=_init_worker, initargs=(ticks,))
    try:
        pending: deque[Any] = deque()
        while True:
            while (sum(not p.ready() for p in pending) < workers and len(pending) < 2 * workers
                   and (following := next(jobs, None)) is not None):
                pending.append(pool.apply_async(_plan_in_worker, (following,)))
            if not pending:
                break
            if pending[0].ready():
                yield pending.popleft().get()
                continue
            try:
                ticks.get(timeout=0.2)
                tick()
            except queue_module.Empty:
                pass
    finally:
        pool.terminate()
        pool.join()


def check_models(models: list[ModelRecord]) -> None:
    if not models:
        raise InvalidInputError("no model to evaluate; train one first")


def predictions_of(
    ranker: Ranker, models: list[ModelRecord], scene: SceneConfig, candidates: list[Sequence]
) -> dict[str, np.ndarray]:
    """Each model's predicted makespans of ``candidates``, and the untrained baselines'."""
    predictions = {m.version: ranker.predict(m, scene, candidates) for m in models}
    for baseline in BASELINES:
        predictions[baseline.name] = baseline.proxy(scene, candidates)
    return predictions


def estimated_attempts(params: EvalParams, kept_attempts: list[int], skipped_attempts: int) -> int:
    """How many attempts the whole evaluation will take, for its progress bar: those of the configurations
    finished so far, and for each one still to plan the mean of the kept ones (``repeats × candidates``
    before any, an upper bound: a configuration with fewer sequences than ``candidates`` plans them all)."""
    per_configuration = (sum(kept_attempts) / len(kept_attempts) if kept_attempts
                         else params.repeats * params.candidates)
    still_to_plan = max(params.configs - len(kept_attempts), 0)
    return skipped_attempts + sum(kept_attempts) + round(still_to_plan * per_configuration)


def run(
    store: DatasetStore, params: EvalParams, models: list[ModelRecord], progress: ProgressFn | None = None,
    baselines_only: bool = False, checkpoint: Checkpoint | None = None,
) -> Evaluation:
    """Sample held-out scenes, predict with every model, plan every candidate ``repeats`` times (the
    planner's kernels compiled first, so no attempt's time includes compiling them); scenes whose first
    repeat plans fewer than ``min_valid`` candidates are replaced. ``baselines_only``: no model is needed,
    the untrained baselines alone rank the attempts (models can rank them later by a replay). With a
    ``checkpoint``, the configurations an interrupted run planned are taken from it and each new one is
    stored in it as it completes."""
    if not baselines_only:
        check_models(models)
    ranker = Ranker(store)
    done = 0
    runs: list[ConfigurationRun] = []
    skipped: list[Skipped] = []

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            kept = [sum(len(repeat) for repeat in r.attempts) for r in runs]
            # a skipped configuration planned its candidates once, in its first repeat
            total = estimated_attempts(params, kept, sum(s.candidates for s in skipped))
            progress(done, max(total, done), f"{len(runs)}/{params.configs} configurations planned"
                     + (f" ({len(skipped)} skipped)" if skipped else ""))

    jobs = (SceneJob(i, scene, params) for i, scene in enumerate(held_out_scenes(store, params)))
    outcomes = (_outcomes(jobs, params.workers, tick) if checkpoint is None
                else checkpoint.outcomes(jobs, lambda rest: _outcomes(rest, params.workers, tick), tick))
    for outcome in outcomes:
        if outcome.skipped is not None:
            skipped.append(outcome.skipped)
            continue
        scene, candidates = outcome.job.scene, outcome.candidates
        predictions = predictions_of(ranker, models, scene, candidates)
        rng = np.random.default_rng([params.seed, outcome.job.index])
        random_orders = [rng.permutation(len(candidates)) for _ in range(params.repeats)]
        runs.append(ConfigurationRun(scene, candidates, outcome.space_size, outcome.attempts, predictions,
                                     random_orders, outcome.planning_s))
        if len(runs) == params.configs:
            break
    if len(runs) < params.configs:
        raise RetampError(
            f"found {len(runs)} of {params.configs} held-out {params.family!r} configurations with at least "
            f"{params.min_valid} validly planned candidates in {params.configs * MAX_SAMPLE_TRIES} seeds "
            f"({len(skipped)} had fewer); lower --min-valid or raise --sequence-budget-s"
        )
    return Evaluation(runs, skipped)


@dataclass
class ModelSummary:
    version: str
    scope: str
    objective: str
    per_configuration: list[dict[str, Any]] = field(default_factory=list)

    def medians(self) -> dict[str, float]:
        keys = ["spearman", "kendall", "top1_regret", *(f"time_to_best_s_{o}" for o in ORDERS), "speedup_vs_random"]
        out = {}
        for k in keys:
            values = [m[k] for m in self.per_configuration if m[k] is not None and not math.isnan(m[k])]
            out[k] = float(np.median(values)) if values else math.nan
        ttb_p, ttb_r = out["time_to_best_s_predicted"], out["time_to_best_s_random"]
        out["speedup_of_medians"] = ttb_r / ttb_p if ttb_p and not math.isnan(ttb_p) else math.nan
        return out


def summarise(runs: list[ConfigurationRun], models: list[ModelRecord]) -> list[ModelSummary]:
    out = [ModelSummary(m.version, m.scope, m.objective) for m in models]
    for s in out:
        s.per_configuration = [{"configuration_id": r.scene.content_hash(), **r.metrics(s.version)} for r in runs]
    return out


def summarise_baseline(runs: list[ConfigurationRun], name: str = BASELINE) -> ModelSummary:
    """The same measures for the order by an untrained proxy (:mod:`services.learning.baseline`), or by the
    :data:`ORACLE`."""
    s = ModelSummary(name, "oracle" if name == ORACLE else "baseline", "none")
    s.per_configuration = [{"configuration_id": r.scene.content_hash(), **r.metrics(name)} for r in runs]
    return s


def training_facts(store: DatasetStore, record: ModelRecord) -> dict[str, Any]:
    """How much data a model saw and what generating it cost: planner compute over every attempt stored for
    the scope's families (successes and failures alike)."""
    import json

    from sqlalchemy import func, select

    from schemas.records import PlanRecord
    from services.dataset.tables import table_of
    from services.learning.scopes import families_of

    plans = table_of(PlanRecord)
    stmt: Any = select(func.count(), func.sum(plans.c.planning_time_s))
    attempts, planner_s = store.index.rows(stmt.where(plans.c.family.in_(families_of(record.scope))))[0]
    summary = json.loads(record.data_summary)
    return {**summary, "scope": record.scope, "objective": record.objective, "attempts": int(attempts),
            "planner_s": round(float(planner_s or 0.0), 1)}
