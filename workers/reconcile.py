"""Re-enqueue unfinished jobs: a job's start task walks its whole tree again, every unit already stored
is found and skipped, and every count is kept once, so re-sending a job only does what is missing.

Two ways a job can be left waiting: the embedded broker does not deliver a message again whose worker
was killed, and a unit over its hard time limit is acknowledged without finishing. So:

- ``retamp serve`` resumes every unfinished job at start-up (:func:`resume_unfinished`);
- ``retamp serve`` (the API process, with or without its own worker: the compose ``api`` service too)
  runs a :class:`Reconciler` thread that, every ``RETAMP_RECONCILE_INTERVAL_S``, re-sends the jobs
  queued or running without progress for ``RETAMP_REQUEUE_AFTER_S`` (:func:`requeue_stale`);
- ``retamp reconcile`` runs the same loop on its own, or one pass with ``--once`` (from cron, say).

A job is claimed in the index before it is sent (see ``services.dataset.jobs.claim_stale``), so several
API processes reconcile the same index without sending a job twice, and a re-sent job is sent again only
after another ``RETAMP_REQUEUE_AFTER_S`` without progress. A unit whose worker dies every time is stopped
by the attempt cap of the tasks (``RETAMP_MAX_UNIT_ATTEMPTS``), not here.
"""

from __future__ import annotations

import logging
import threading
from datetime import datetime, timedelta

from celery import Celery

from retamp.settings import Settings
from schemas.records import utc_now
from services.dataset import jobs
from services.dataset.store import DatasetStore
from services.pipeline.params import JOB_KIND
from workers.dispatch import submit
from workers.tasks.jobs import START_JOB

log = logging.getLogger(__name__)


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


def requeue_stale(store: DatasetStore, app: Celery, requeue_after_s: float, now: datetime | None = None) -> list[str]:
    """Send again the start task of each job without progress for ``requeue_after_s``; returns their ids."""
    before = (now or utc_now()) - timedelta(seconds=requeue_after_s)
    ids = jobs.claim_stale(store.index, JOB_KIND, before)
    for job_id in ids:
        submit(app, START_JOB, job_id)
    return ids


class Reconciler(threading.Thread):
    """A daemon thread running :func:`requeue_stale` every ``settings.reconcile_interval_s`` until stopped.

    A pass that fails (the index or the broker away) is logged and the next one tries again."""

    def __init__(self, settings: Settings, app: Celery) -> None:
        super().__init__(name="retamp-reconciler", daemon=True)
        self.settings = settings
        self.app = app
        self._stop_event = threading.Event()

    def run(self) -> None:
        with DatasetStore(self.settings) as store:
            while not self._stop_event.wait(self.settings.reconcile_interval_s):
                self.run_once(store)

    def run_once(self, store: DatasetStore) -> list[str]:
        try:
            ids = requeue_stale(store, self.app, self.settings.requeue_after_s)
        except Exception:
            log.exception("reconciling stale jobs failed; trying again in %s s", self.settings.reconcile_interval_s)
            return []
        if ids:
            log.warning("re-sent %d job(s) without progress for %s s: %s", len(ids), self.settings.requeue_after_s,
                        ", ".join(ids))
        return ids

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop_event.set()
        if self.is_alive():
            self.join(timeout_s)
