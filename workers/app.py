"""The one Celery app of retamp, configured from the settings.

JSON only, late acknowledgement (a task lost with its worker is delivered again), one message prefetched
per process, soft and hard time limits below the broker's visibility timeout, retries capped. No result
backend: the SQL index carries every job's state and progress.

Queues: ``jobs`` (generate jobs: plan and drop units) and ``training``. A tasks module is registered by
adding its name to :data:`TASK_MODULES`; its tasks go to the queue that :data:`ROUTES` gives their name.
"""

from __future__ import annotations

import os
from typing import Any

from celery import Celery

from retamp.settings import Settings, get_settings
from services.dataset.store import DatasetStore
from workers.broker import broker_url, is_embedded
from workers.recent import RecentTrajectories

QUEUES = ("jobs", "training")
TASK_MODULES = ("workers.tasks.jobs", "workers.tasks.training")
ROUTES = {"retamp.train": {"queue": "training"}, "retamp.*": {"queue": "jobs"}}

VISIBILITY_TIMEOUT_S = 6 * 3600
"""How long Redis waits for an acknowledgement before delivering a message again."""
HARD_TIME_LIMIT_S = 2 * 3600
"""A unit plans one configuration with a search budget of at most an hour (GenerateParams.budget_s)."""
SOFT_TIME_LIMIT_S = HARD_TIME_LIMIT_S - 300
MAX_RETRIES = 3


class RetampCelery(Celery):
    """The Celery app with the settings it was built from, one open dataset store per process and the
    trajectories this process planned last."""

    def __init__(self, settings: Settings, **kwargs: Any) -> None:
        super().__init__("retamp", **kwargs)
        self.settings = settings
        self._store: DatasetStore | None = None
        self._store_pid = 0
        self.recent = RecentTrajectories()

    def store(self) -> DatasetStore:
        """The dataset store of this process, opened at first use (after a fork, anew)."""
        if self._store is None or self._store_pid != os.getpid():
            self._store = DatasetStore(self.settings).open()
            self._store_pid = os.getpid()
        return self._store

    def close_store(self) -> None:
        if self._store is not None and self._store_pid == os.getpid():
            self._store.close()
        self._store = None


def create_celery(settings: Settings | None = None, eager: bool = False) -> RetampCelery:
    """The app for ``settings``; ``eager`` runs every task in the calling process (tests)."""
    settings = settings or get_settings()
    url = broker_url(settings)
    app = RetampCelery(settings, broker=url, include=list(TASK_MODULES))
    transport_options: dict[str, Any] = {} if is_embedded(url) else {"visibility_timeout": VISIBILITY_TIMEOUT_S}
    app.conf.update(
        task_serializer="json",
        accept_content=["json"],
        result_serializer="json",
        result_backend=None,
        task_ignore_result=True,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_soft_time_limit=SOFT_TIME_LIMIT_S,
        task_time_limit=HARD_TIME_LIMIT_S,
        broker_transport_options=transport_options,
        broker_connection_retry_on_startup=True,
        task_default_queue="jobs",
        task_routes=ROUTES,
        task_always_eager=eager,
        task_eager_propagates=False,  # workers.dispatch.submit raises what an eager task ended with
        worker_hijack_root_logger=False,
        worker_enable_remote_control=not is_embedded(url),
    )
    if eager:
        app.loader.import_default_modules()
    return app
