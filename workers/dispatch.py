"""Sending tasks by their stable names to the queue their name is routed to."""

from __future__ import annotations

import fnmatch

from celery import Celery

from workers.app import ROUTES


def queue_for(name: str) -> str:
    for pattern, route in ROUTES.items():
        if fnmatch.fnmatchcase(name, pattern):
            return route["queue"]
    return "jobs"


def submit(app: Celery, name: str, *args: object) -> None:
    """Enqueue task ``name`` with JSON arguments (run it at once when the app is eager)."""
    if app.conf.task_always_eager:
        # throw=False lets apply() run a task's retries; get() then raises the error it ended with
        app.tasks[name].apply(args=list(args), throw=False).get()
    else:
        app.send_task(name, args=list(args), queue=queue_for(name))


class CeleryDispatcher:
    """What the API sends work through: the Celery app of the settings."""

    def __init__(self, app: Celery) -> None:
        self.app = app

    def submit(self, name: str, *args: object) -> None:
        submit(self.app, name, *args)

    def check(self) -> None:
        """Raise when the broker does not answer within a few seconds."""
        if self.app.conf.task_always_eager:
            return
        with self.app.connection_for_write() as conn:
            conn.ensure_connection(max_retries=1, timeout=3)
