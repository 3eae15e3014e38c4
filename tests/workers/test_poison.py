"""Poison and lost messages on real worker processes (broker on Redis, index on PostgreSQL): a unit whose
worker process is killed each time it runs fails its job once past the attempt cap, and a job whose
start message was lost is re-sent by ``retamp reconcile --once`` and finishes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from retamp.settings import Settings
from services.dataset import jobs
from services.dataset.store import DatasetStore
from services.pipeline.params import JOB_KIND, GenerateParams, planned_units
from tests.workers.conftest import JOBS_REDIS_URL, Worker, empty_redis
from tests.workers.test_integration import wait_for

KILLING_WORKER = (
    "import os, signal, sys\n"
    "import workers.tasks.jobs as tasks\n"
    "def killed(*_args):\n"
    "    os.kill(os.getpid(), signal.SIGKILL)\n"
    "tasks.plan_unit = killed\n"
    "from retamp.cli.main import app\n"
    "app(sys.argv[1:])\n"
)


@pytest.fixture
def redis_url() -> Iterator[str]:
    yield from empty_redis(JOBS_REDIS_URL)


def _env(settings: Settings, **extra: str) -> dict[str, str]:
    return {**os.environ, "RETAMP_DATA": str(settings.data), "RETAMP_DATABASE_URL": settings.database_url or "",
            "RETAMP_BROKER_URL": settings.broker_url or "", **extra}


def _job(store: DatasetStore, seed: int) -> str:
    params = GenerateParams(family="random", configs=1, drops=0, plans=1, robots=1, objects=1, seed=seed, budget_s=2.0)
    return store.create_job(JOB_KIND, params.to_json(), total=planned_units(params)).job_id


@pytest.fixture
def store(production: Settings) -> Iterator[DatasetStore]:
    with DatasetStore(production) as s:
        yield s


def test_a_unit_that_kills_its_worker_every_time_fails_its_job_past_the_cap(
    production: Settings, store: DatasetStore, tmp_path: Path
) -> None:
    job_id = _job(store, seed=11)
    log = open(tmp_path / "killing-worker.log", "wb")  # noqa: SIM115 (closed below)
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLING_WORKER, "worker", "--queues", "jobs", "--concurrency", "1",
         "--name", f"poison-{uuid.uuid4().hex[:8]}@localhost"],
        env=_env(production, RETAMP_MAX_UNIT_ATTEMPTS="2"), stdout=log, stderr=subprocess.STDOUT,
    )
    try:
        from workers.app import create_celery
        from workers.dispatch import submit

        submit(create_celery(production), "retamp.start_job", job_id)
        failed = wait_for(lambda: (j := store.get_job(job_id)).state not in jobs.ACTIVE_STATES and j, 180,
                          "the poison job to end")
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
    assert failed.state == "failed" and failed.error is not None, failed
    # the start task plans root 0 itself: both count the start, the first checked names the failure
    assert failed.error.startswith("start: started 3 times without finishing (at most 2"), failed.error
    assert failed.done == 0 and store.stats().plans == 0
    assert "WorkerLostError" in (tmp_path / "killing-worker.log").read_text()


def test_a_job_whose_start_message_was_lost_is_re_sent_by_reconcile_and_finishes(
    production: Settings, store: DatasetStore, start_worker: Worker
) -> None:
    job_id = _job(store, seed=12)  # the row is committed, its message never reached the broker
    start_worker()
    out = subprocess.run(
        [sys.executable, "-m", "retamp.cli.main", "reconcile", "--once"], env=_env(production),
        capture_output=True, text=True, timeout=120, check=True,
    )
    assert out.stdout.split() == [] and "re-sent 0 job(s)" in out.stderr  # not yet stale for the default 3 h
    out = subprocess.run(
        [sys.executable, "-m", "retamp.cli.main", "reconcile", "--once", "--requeue-after", "0"],
        env=_env(production), capture_output=True, text=True, timeout=120, check=True,
    )
    assert out.stdout.split() == [job_id], out.stderr
    done = wait_for(lambda: (j := store.get_job(job_id)).state == "done" and j, 180, "the re-sent job to finish")
    assert done.done == done.total == 2 - 1
    assert jobs.list_jobs(store.index, kind=jobs.ATTEMPT_KIND) == []
