"""A unit that cannot run ends its job ``failed`` with the reason; a job that is gone is left alone."""

from __future__ import annotations

from pathlib import Path

from retamp.settings import Settings
from services.dataset import jobs
from services.pipeline.params import JOB_KIND, GenerateParams, planned_units
from workers.app import create_celery
from workers.dispatch import submit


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
