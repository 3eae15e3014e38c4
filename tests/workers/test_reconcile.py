"""Stale jobs are claimed once and re-sent; starts of a unit are counted until it finishes, and a unit
started past the cap fails its job (SQLite and PostgreSQL for the index functions; tasks run eagerly)."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest

from retamp.settings import Settings
from schemas.records import JobRecord, PlanFilter, utc_now
from services.dataset import jobs
from services.dataset.store import DatasetStore
from services.pipeline.params import JOB_KIND, GenerateParams, planned_units
from workers.app import create_celery
from workers.dispatch import submit
from workers.reconcile import requeue_stale
from workers.tasks.jobs import ROOT_UNIT, START_JOB


@pytest.fixture(params=["sqlite", "postgresql"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[DatasetStore]:
    url = request.getfixturevalue("postgres_url") if request.param == "postgresql" else None
    with DatasetStore(Settings(data=tmp_path / "data", database_url=url)) as s:
        yield s


def _job(store: DatasetStore, seed: int = 1) -> JobRecord:
    params = GenerateParams(family="random", configs=1, drops=0, plans=1, robots=1, objects=1, seed=seed)
    return store.create_job(JOB_KIND, params.to_json(), total=planned_units(params))


def test_a_stale_job_is_claimed_once_and_again_only_after_another_wait(store: DatasetStore) -> None:
    stale, finished = _job(store, 1), _job(store, 2)
    jobs.update_job(store.index, finished.job_id, state="done")
    assert jobs.claim_stale(store.index, JOB_KIND, stale.created - timedelta(seconds=1)) == []
    before = utc_now() + timedelta(microseconds=1)
    assert jobs.claim_stale(store.index, JOB_KIND, before) == [stale.job_id]
    assert jobs.claim_stale(store.index, JOB_KIND, before) == []  # another process finds it claimed
    claimed = store.get_job(stale.job_id)
    assert claimed.state == "queued" and claimed.updated > before and claimed.done == 0
    assert jobs.claim_stale(store.index, JOB_KIND, claimed.updated + timedelta(microseconds=1)) == [stale.job_id]
    assert jobs.claim_stale(store.index, "train", utc_now() + timedelta(seconds=1)) == []


def test_starts_of_a_unit_count_up_until_it_finishes_and_are_no_jobs(store: DatasetStore) -> None:
    job = _job(store)
    assert [jobs.begin_attempt(store.index, job.job_id, "u") for _ in range(3)] == [1, 2, 3]
    assert jobs.begin_attempt(store.index, job.job_id, "v") == 1
    jobs.end_attempt(store.index, job.job_id, "u")
    assert jobs.begin_attempt(store.index, job.job_id, "u") == 1
    assert [j.job_id for j in jobs.list_jobs(store.index)] == [job.job_id]
    assert len(jobs.list_jobs(store.index, kind=jobs.ATTEMPT_KIND)) == 2
    assert store.get_job(job.job_id) == job  # counting starts is no progress of the job


def test_counting_a_unit_done_can_forget_its_starts_in_the_same_transaction(store: DatasetStore) -> None:
    job = _job(store)
    jobs.start_job(store.index, job.job_id)
    assert jobs.begin_attempt(store.index, job.job_id, "u") == 1
    jobs.complete_unit(store.index, job.job_id, "plan a", 0)  # not the message's last unit: still counted
    assert len(jobs.list_jobs(store.index, kind=jobs.ATTEMPT_KIND)) == 1
    assert jobs.complete_unit(store.index, job.job_id, "plan b", 1, attempt="u").state == "done"
    assert jobs.list_jobs(store.index, kind=jobs.ATTEMPT_KIND) == []
    assert jobs.begin_attempt(store.index, job.job_id, "u") == 1


def test_a_message_started_past_the_cap_fails_its_job_without_running(tmp_path: Path) -> None:
    app = create_celery(Settings(data=tmp_path, max_unit_attempts=2), eager=True)
    store = app.store()
    job = _job(store)
    for _ in range(2):  # two deliveries whose worker was killed before the start (and its root 0) finished
        jobs.begin_attempt(store.index, job.job_id, START_JOB)
    submit(app, START_JOB, job.job_id)
    failed = store.get_job(job.job_id)
    assert failed.state == "failed" and failed.error is not None, failed
    assert failed.error.startswith("start: started 3 times without finishing (at most 2, RETAMP_MAX_UNIT_ATTEMPTS)")
    assert store.stats().configurations == 0
    assert store.list_plans(PlanFilter(), limit=10) == []
    app.close_store()


def test_a_root_message_started_past_the_cap_fails_its_job(tmp_path: Path) -> None:
    app = create_celery(Settings(data=tmp_path, max_unit_attempts=1), eager=True)
    store = app.store()
    params = GenerateParams(family="random", configs=2, drops=0, plans=1, robots=1, objects=1, seed=5)
    job = store.create_job(JOB_KIND, params.to_json(), total=planned_units(params))
    jobs.begin_attempt(store.index, job.job_id, f"{ROOT_UNIT}:1")
    submit(app, START_JOB, job.job_id)  # eager: root 1 runs as it is sent, and root 0 then finds the job failed
    failed = store.get_job(job.job_id)
    assert failed.state == "failed" and failed.error is not None, failed
    assert failed.error.startswith("root 1: started 2 times without finishing (at most 1"), failed.error
    assert failed.done == 0 and store.stats().configurations == 0
    app.close_store()


def test_a_stale_job_is_re_sent_and_runs_to_done_leaving_no_start_counts(tmp_path: Path) -> None:
    app = create_celery(Settings(data=tmp_path, max_unit_attempts=1), eager=True)
    store = app.store()
    job = _job(store)  # stored, its start message lost
    assert requeue_stale(store, app, 3600.0) == []
    assert requeue_stale(store, app, 0.0) == [job.job_id]
    done = store.get_job(job.job_id)
    assert done.state == "done" and done.done == done.total == 1, done
    assert jobs.list_jobs(store.index, kind=jobs.ATTEMPT_KIND) == []
    submit(app, START_JOB, job.job_id)  # a duplicate of a finished job does nothing
    assert requeue_stale(store, app, 0.0) == []
    assert store.get_job(job.job_id) == done
    app.close_store()
