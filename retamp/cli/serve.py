"""``retamp serve``: the API (uvicorn) and a real Celery worker process, on the settings' index and broker
(by default SQLite and the embedded broker in the data folder: no servers to install).

It resumes unfinished jobs at start-up and, while it runs, re-sends jobs left without progress
(``workers.reconcile``), also with ``--workers 0`` (the API of a production deployment)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Annotated

import typer

from retamp.cli.common import DataOption, err_console, handle_errors, settings_for
from retamp.settings import Settings

WORKER_STOP_S = 20.0


@contextmanager
def worker_process(
    settings: Settings, concurrency: int, queues: str = "jobs,training"
) -> Iterator[subprocess.Popen[bytes]]:
    """A ``retamp worker`` child on the same settings, stopped (warm shutdown, then killed) on exit."""
    env = {**os.environ, "RETAMP_DATA": str(Path(settings.data).resolve())}
    for name, value in (("RETAMP_DATABASE_URL", settings.database_url), ("RETAMP_BROKER_URL", settings.broker_url)):
        if value:
            env[name] = value
    cmd = [sys.executable, "-m", "retamp.cli.main", "worker", "--queues", queues, "--concurrency", str(concurrency),
           "--loglevel", "WARNING"]
    proc = subprocess.Popen(cmd, env=env)
    try:
        yield proc
    finally:
        stop(proc)


def stop(proc: subprocess.Popen[bytes], timeout_s: float = WORKER_STOP_S) -> None:
    """SIGTERM (a warm shutdown), then SIGKILL after ``timeout_s``."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def serve(
    host: Annotated[str | None, typer.Option(help="address to bind (default: RETAMP_API_HOST)")] = None,
    port: Annotated[int | None, typer.Option(min=1, max=65535, help="port (default: RETAMP_API_PORT)")] = None,
    workers: Annotated[int, typer.Option("--workers", min=0, max=64, help="worker processes (0: API only)")] = 1,
    data: DataOption = None,
) -> None:
    """Serve the API and run a worker until Ctrl-C or SIGTERM; OpenAPI docs at /docs."""
    import uvicorn

    from api.app import check_settings, create_app
    from services.dataset.store import open_store
    from services.learning.derived import warm_up
    from services.planning.warmup import ensure_compiled
    from workers.app import create_celery
    from workers.reconcile import Reconciler, resume_unfinished

    settings = settings_for(data)
    overrides = {k: v for k, v in (("api_host", host), ("api_port", port)) if v is not None}
    if overrides:
        settings = settings.model_copy(update=overrides)
    try:
        check_settings(settings)
        celery = create_celery(settings)
        with open_store(settings) as store:  # creates the data folder, migrates the index before the worker starts
            resumed = resume_unfinished(store, celery) if workers else []
        app = create_app(settings)
    except Exception as exc:
        handle_errors(exc)
    if resumed:
        err_console.print(f"retamp: resuming {len(resumed)} unfinished job(s)")
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # stop the worker too, not just this process
    err_console.print(f"retamp: API on http://{settings.api_host}:{settings.api_port} (docs at /docs), "
                      f"{workers} worker process(es), data in {settings.data}")
    with err_console.status("compiling the planner's kernels (minutes on a machine's first start, then seconds)"):
        ensure_compiled()  # the API samples scenes on the sphere model: compiled before the port opens
        warm_up()  # and ranks with the derived features' kernel
    server = uvicorn.Server(uvicorn.Config(app, host=settings.api_host, port=settings.api_port, log_level="warning"))
    reconciler = Reconciler(settings, celery)
    reconciler.start()
    try:
        if workers == 0:
            with suppress(KeyboardInterrupt):
                server.run()
            return
        # uvicorn re-raises SIGINT/SIGTERM after its shutdown: suppressed here, after the worker has stopped
        with suppress(KeyboardInterrupt), worker_process(settings, workers):
            server.run()
    finally:
        reconciler.stop()
    err_console.print("retamp: stopped")
