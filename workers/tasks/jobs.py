"""Tasks of generate jobs: start a job, plan one root configuration (sampled there), plan one configuration,
drop from one plan.

Each takes ids, loads the job's parameters from the index, calls one unit of ``services.pipeline`` and
counts the unit in the index. A unit enqueues the units it creates before it counts itself, so a worker
lost in between leaves a duplicate (which writes and counts nothing) rather than a job that never ends.
A cancelled or failed job's pending units do nothing. The unit that finishes a job asks the training queue to
refit the job's family model and the unified model; the training task refits only when enough new plans
came in since the scope's latest model (``RETAMP_RETRAIN_THRESHOLD``).

A task whose unit creates planning units sends all but one and runs that one itself, under its own error
label: the start task its first root, a drop its first g¹. A chain of units so waits for the broker once
per planning unit, not twice, and no task plans more than one configuration (the time limits hold as they
are). A drop hands the plan unit's trajectory over in memory when the same process planned it
(``workers.recent``), checked against the digest in the index, instead of reading its file back.

Every start of a message's unit is counted in the index until its work is done (forgotten in the
transaction that counts its last unit); a unit started more than ``RETAMP_MAX_UNIT_ATTEMPTS`` times (a
message whose worker is killed each time it runs, which late acknowledgement would otherwise deliver
forever) fails its job with that reason instead of running.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

from celery import Task, shared_task
from celery.exceptions import Retry, SoftTimeLimitExceeded

from retamp.errors import RetampError
from schemas.records import ConfigurationRecord, JobRecord
from services.dataset import jobs
from services.dataset.errors import NotFoundError
from services.dataset.index import SqlIndex
from services.dataset.store import DatasetStore
from services.learning.scopes import UNIFIED
from services.learning.training import TrainParams
from services.pipeline.params import GenerateParams, subtree_units
from services.pipeline.units import drop_unit, plan_unit, root_configuration
from workers.app import MAX_RETRIES, RetampCelery
from workers.dispatch import submit
from workers.tasks.training import TRAIN

START_JOB = "retamp.start_job"
ROOT_UNIT = "retamp.root_unit"
PLAN_UNIT = "retamp.plan_unit"
DROP_UNIT = "retamp.drop_unit"
REFIT_OBJECTIVE = "pairwise"
"""The objective of refits a finished job asks for (it ranks better than the MSE one on the ranking data)."""



@dataclass
class Attempt:
    """The counted start of one message's unit, forgotten (in the transaction that counts the unit done) when
    the message's last unit finishes."""

    job_id: str
    key: str | None

    def complete(self, app: RetampCelery, index: SqlIndex, unit: str, units: int, last: bool = True) -> None:
        """Count ``unit`` done; with ``last``, the message's work is finished and its starts are forgotten.
        When the job is done now, ask for the refits it may have made due."""
        job = jobs.complete_unit(index, self.job_id, unit, units, attempt=self.key if last else None)
        if last:
            self.key = None
        if job.state == "done":
            family = GenerateParams.from_json(jobs.job_params(job)).family
            for scope in (family, UNIFIED):
                submit(app, TRAIN, scope, False, TrainParams.epochs, REFIT_OBJECTIVE, "")


Body = Callable[[RetampCelery, DatasetStore, GenerateParams, Attempt], None]


def run_unit(task: Task, job_id: str, unit: str, body: Body, *args: object) -> str:
    """Run ``body`` for a live job, its start counted under the task's name and ``args``; retry unexpected
    errors (a database restarting, say) up to the cap, then fail the job. Errors of retamp (bad input,
    missing rows) and the soft time limit fail it at once."""
    app = cast(RetampCelery, task.app)
    try:
        store = app.store()
        job = jobs.get_job(store.index, job_id)
    except NotFoundError:
        return "missing"
    except Exception as exc:
        _retry(task, exc)  # without the index, the job cannot even be marked failed
        raise
    if job.state in jobs.FINAL_STATES:
        return job.state
    key = ":".join([task.name, *map(str, args)])
    attempt = Attempt(job_id, key)
    try:
        starts = jobs.begin_attempt(store.index, job_id, key)
    except Exception as exc:
        _retry(task, exc)
        raise
    cap = app.settings.max_unit_attempts
    if starts > cap:
        jobs.fail_job(store.index, job_id, f"{unit}: started {starts} times without finishing (at most {cap}, "
                      "RETAMP_MAX_UNIT_ATTEMPTS): its worker was lost each time (killed, out of memory, or over the "
                      "hard time limit)")
        return "failed"
    outcome = _guarded(task, store, job, unit, lambda params: body(app, store, params, attempt))
    if outcome == "ok" and attempt.key is not None:
        jobs.end_attempt(store.index, job_id, attempt.key)
    return outcome


def run_inner(task: Task, store: DatasetStore, job_id: str, unit: str, body: Body, attempt: Attempt) -> str:
    """Run the unit ``body`` inside the running message's unit, unless the job has finished meanwhile: with
    the message's attempt (whose start count covers it) and its own error label."""
    job = jobs.get_job(store.index, job_id)
    if job.state in jobs.FINAL_STATES:
        return job.state
    app = cast(RetampCelery, task.app)
    return _guarded(task, store, job, unit, lambda params: body(app, store, params, attempt))


def _guarded(task: Task, store: DatasetStore, job: JobRecord, unit: str, run: Callable[[GenerateParams], None]) -> str:
    """Run the unit on the job's parameters; a failure fails the job (after the retries, when unexpected)."""
    job_id = job.job_id
    try:
        run(GenerateParams.from_json(jobs.job_params(job)))
    except (RetampError, SoftTimeLimitExceeded) as exc:
        jobs.fail_job(store.index, job_id, f"{unit}: {type(exc).__name__}: {exc}")
        return "failed"
    except Retry:
        raise  # from a unit run inside this one: its retry is this task's
    except Exception as exc:
        _retry(task, exc)
        jobs.fail_job(store.index, job_id, f"{unit}: {type(exc).__name__}: {exc} (after {MAX_RETRIES} retries)")
        return "failed"
    return "ok"


def _retry(task: Task, exc: Exception) -> None:
    """Send the task again later (raises) while retries are left; return when they are spent."""
    if task.request.retries < MAX_RETRIES:
        raise task.retry(exc=exc, countdown=min(60, 2**task.request.retries)) from exc


@shared_task(name=START_JOB, bind=True, max_retries=MAX_RETRIES)
def start_job(self: Task, job_id: str) -> str:
    """Mark the job running, enqueue a root unit per configuration it starts from but the first, and plan the
    first here (one broker hop less per job; the other roots are out for other workers before it starts)."""

    def body(app: RetampCelery, store: DatasetStore, params: GenerateParams, attempt: Attempt) -> None:
        jobs.start_job(store.index, job_id)
        for i in range(1, params.configs):
            submit(app, ROOT_UNIT, job_id, i)
        if params.configs:
            run_inner(self, store, job_id, "root 0", _root(job_id, 0), attempt)

    return run_unit(self, job_id, "start", body)


@shared_task(name=ROOT_UNIT, bind=True, max_retries=MAX_RETRIES)
def plan_root(self: Task, job_id: str, index: int) -> str:
    """Sample (or load) the job's ``index``-th configuration and plan it (the unit stores it)."""

    return run_unit(self, job_id, f"root {index}", _root(job_id, index), index)


def _root(job_id: str, index: int) -> Body:
    def body(app: RetampCelery, store: DatasetStore, params: GenerateParams, attempt: Attempt) -> None:
        _plan(app, store, params, attempt, root_configuration(params, store, index), 0)

    return body


@shared_task(name=PLAN_UNIT, bind=True, max_retries=MAX_RETRIES)
def plan_configuration(self: Task, job_id: str, configuration_id: str, level: int) -> str:
    """Plan one stored configuration."""
    return run_unit(self, job_id, f"plan {configuration_id[:12]}", _stored(configuration_id, level),
                    configuration_id, level)


def _stored(configuration_id: str, level: int) -> Body:
    def body(app: RetampCelery, store: DatasetStore, params: GenerateParams, attempt: Attempt) -> None:
        _plan(app, store, params, attempt, store.get_configuration(configuration_id), level)

    return body


def _plan(
    app: RetampCelery, store: DatasetStore, params: GenerateParams, attempt: Attempt, config: ConfigurationRecord,
    level: int,
) -> None:
    """Plan ``config``; enqueue the drop from its best plan when the job goes deeper; count the unit."""
    planned = plan_unit(params, store, config)
    goes_on = planned.best is not None and level < params.depth and params.drops > 0
    if goes_on and planned.best is not None:
        if planned.trajectory is not None:
            app.recent.put(planned.best.plan_id, planned.trajectory)
        submit(app, DROP_UNIT, attempt.job_id, planned.best.plan_id, level)
    unreached = 0 if goes_on or level == params.depth else subtree_units(params, level) - 1
    attempt.complete(app, store.index, f"plan:{level}:{config.parent_plan_id}:{config.configuration_id}", 1 + unreached)


@shared_task(name=DROP_UNIT, bind=True, max_retries=MAX_RETRIES)
def drop_from_plan(self: Task, job_id: str, plan_id: str, level: int) -> str:
    """Drop from one plan; enqueue a plan unit per feasible g¹ but the first, count the units lost to the
    others, then run the first g¹'s plan unit here."""

    def body(app: RetampCelery, store: DatasetStore, params: GenerateParams, attempt: Attempt) -> None:
        plan = store.get_plan(plan_id)
        dropped = drop_unit(params, store, plan, app.recent.get(plan))
        for child in dropped.children[1:]:
            submit(app, PLAN_UNIT, job_id, child.configuration_id, level + 1)
        lost = params.drops - len(dropped.children)
        attempt.complete(app, store.index, f"drop:{plan_id}", lost * subtree_units(params, level + 1),
                         last=not dropped.children)
        if dropped.children:
            first = dropped.children[0].configuration_id
            run_inner(self, store, job_id, f"plan {first[:12]}", _stored(first, level + 1), attempt)

    return run_unit(self, job_id, f"drop {plan_id[:12]}", body, plan_id, level)


__all__ = [
    "DROP_UNIT", "PLAN_UNIT", "ROOT_UNIT", "START_JOB", "drop_from_plan", "plan_configuration", "plan_root", "start_job"
]
