"""Re-enqueue unfinished jobs: a job's start task walks its whole tree again, every unit already stored
is found and skipped, and every count is kept once, so re-sending a job only does what is missing.

``retamp serve`` calls this at start-up: a message the embedded broker had handed to a worker that was
then killed is not delivered again, and the job would wait for it forever.
"""

from __future__ import annotations

from celery import Celery

from services.dataset import jobs
from services.dataset.store import DatasetStore
from services.pipeline.params import JOB_KIND
from workers.dispatch import submit
from workers.tasks.jobs import START_JOB


def unfinished(store: DatasetStore) -> list[str]:
    """Ids of the generate jobs still queued or running."""
    ids: list[str] = []
    for state in jobs.ACTIVE_STATES:
        offset = 0
        while page := jobs.list_jobs(store.index, state=state, kind=JOB_KIND, limit=jobs.MAX_PAGE, offset=offset):
            ids += [j.job_id for j in page]
            offset += len(page)
    return ids


def resume_unfinished(store: DatasetStore, app: Celery) -> list[str]:
    """Send the start task of every unfinished job again; returns their ids."""
    ids = unfinished(store)
    for job_id in ids:
        submit(app, START_JOB, job_id)
    return ids
