"""``retamp worker``: a Celery worker on the broker and index of the settings (Redis and PostgreSQL in
production, the embedded broker and SQLite by default)."""

from __future__ import annotations

import os
import socket
from typing import Annotated

import typer

from retamp.cli.common import DataOption, fail, settings_for

QUEUE_HELP = "comma-separated queues to serve: jobs, training"


def worker(
    queues: Annotated[str, typer.Option(help=QUEUE_HELP)] = "jobs",
    concurrency: Annotated[int, typer.Option(min=1, max=64, help="worker processes")] = 1,
    name: Annotated[str | None, typer.Option(help="node name (default: retamp-<pid>@<host>)")] = None,
    loglevel: Annotated[str, typer.Option(help="log level of the worker")] = "INFO",
    data: DataOption = None,
) -> None:
    """Run a worker that executes retamp's tasks until it is stopped (Ctrl-C or SIGTERM: warm shutdown)."""
    from workers.app import QUEUES, create_celery

    chosen = [q.strip() for q in queues.split(",") if q.strip()]
    unknown = sorted(set(chosen) - set(QUEUES))
    if not chosen or unknown:
        fail(f"unknown queue(s) {unknown or queues!r}; known: {', '.join(QUEUES)}")
    settings = settings_for(data)
    app = create_celery(settings)
    node = name or f"retamp-{os.getpid()}@{socket.gethostname()}"
    argv = ["worker", "-Q", ",".join(chosen), "-c", str(concurrency), "-n", node, "--loglevel", loglevel,
            "--without-mingle", "--without-gossip"]
    app.worker_main(argv)
