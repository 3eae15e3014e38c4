"""A task whose unit creates planning units runs one of them itself: a job of two roots with one drop each
is four messages (start, the second root, two drops), not seven, and counts every unit once."""

from __future__ import annotations

from pathlib import Path

import pytest

import workers.tasks.jobs as tasks
from retamp.settings import Settings
from services.dataset import jobs
from services.pipeline.params import JOB_KIND, GenerateParams, planned_units
from workers.app import RetampCelery, create_celery
from workers.dispatch import submit
from workers.tasks.training import TRAIN


def test_the_first_root_and_the_first_g1_run_in_the_task_that_creates_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sent: list[str] = []

    def counting(app: RetampCelery, name: str, *args: object) -> None:
        sent.append(name)
        submit(app, name, *args)

    monkeypatch.setattr(tasks, "submit", counting)
    app = create_celery(Settings(data=tmp_path), eager=True)
    store = app.store()
    params = GenerateParams(family="random", configs=2, drops=1, plans=1, depth=1, robots=1, objects=1, seed=3,
                            budget_s=2.0)
    job = store.create_job(JOB_KIND, params.to_json(), total=planned_units(params))
    counting(app, tasks.START_JOB, job.job_id)
    done = store.get_job(job.job_id)
    assert done.state == "done" and done.done == done.total == 4, done
    assert sent[-2:] == [TRAIN, TRAIN]  # the finished job asks for the refits (the threshold decides)
    sent = sent[:-2]
    drops = sent.count(tasks.DROP_UNIT)
    assert sent[:2] == [tasks.START_JOB, tasks.ROOT_UNIT] and sent.count(tasks.ROOT_UNIT) == 1
    assert tasks.PLAN_UNIT not in sent and 1 <= drops <= 2 and len(sent) == 2 + drops, sent
    assert jobs.list_jobs(store.index, kind=jobs.ATTEMPT_KIND) == []
    counting(app, tasks.START_JOB, job.job_id)  # a duplicate start of the finished job does nothing
    assert store.get_job(job.job_id) == done
    app.close_store()
