"""A unit that cannot run ends its job ``failed`` with the reason; a job that is gone is left alone."""

from __future__ import annotations

from pathlib import Path

import pytest

from retamp.settings import Settings
from services.dataset import jobs
from services.pipeline.params import JOB_KIND, GenerateParams, planned_units
from workers.app import MAX_RETRIES, create_celery
from workers.dispatch import submit
from workers.tasks import jobs as tasks


def test_a_unit_on_a_missing_configuration_fails_its_job_with_the_reason(tmp_path: Path) -> None:
    app = create_celery(Settings(data=tmp_path), eager=True)
    store = app.store()
    params = GenerateParams(family="random", roots=("f" * 64,), drops=0, plans=1)
    job = store.create_job(JOB_KIND, params.to_json(), total=planned_units(params))
    submit(app, "retamp.start_job", job.job_id)
    failed = store.get_job(job.job_id)
    assert failed.state == "failed" and failed.error is not None
    assert "root 0" in failed.error and "no configuration with id 'ffff" in failed.error
    submit(app, "retamp.plan_unit", job.job_id, "f" * 64, 0)  # a pending unit of a failed job does nothing
    assert store.get_job(job.job_id) == failed
    assert jobs.list_jobs(store.index, state="failed") == [failed]
    submit(app, "retamp.start_job", "no-such-job")  # acknowledged, nothing written
    app.close_store()


def test_an_unexpected_error_is_retried_up_to_the_cap_then_fails_the_job(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[str] = []

    def broken(*_args: object) -> None:
        calls.append("plan")
        raise RuntimeError("database restarting")

    monkeypatch.setattr(tasks, "plan_unit", broken)
    app = create_celery(Settings(data=tmp_path), eager=True)
    store = app.store()
    params = GenerateParams(family="random", configs=1, drops=0, plans=1, robots=1, objects=1, seed=5)
    job = store.create_job(JOB_KIND, params.to_json(), total=planned_units(params))
    submit(app, "retamp.start_job", job.job_id)
    failed = store.get_job(job.job_id)
    assert len(calls) == 1 + MAX_RETRIES
    assert failed.state == "failed" and failed.error is not None and "after 3 retries" in failed.error
    app.close_store()
