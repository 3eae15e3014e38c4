"""``retamp reconcile``: re-send the jobs left queued or running without progress (see ``workers.reconcile``).

``retamp serve`` already does this every ``RETAMP_RECONCILE_INTERVAL_S``; this command is for a deployment
whose API runs elsewhere, or for one pass from cron (``--once``)."""

from __future__ import annotations

from typing import Annotated

import typer

from retamp.cli.common import DataOption, err_console, handle_errors, settings_for


def reconcile(
    once: Annotated[bool, typer.Option("--once", help="one pass, then exit")] = False,
    requeue_after: Annotated[
        float | None,
        typer.Option(min=0.0, help="seconds without progress, 0: any (default: RETAMP_REQUEUE_AFTER_S)"),
    ] = None,
    interval: Annotated[
        float | None, typer.Option(min=0.1, help="seconds between passes (default: RETAMP_RECONCILE_INTERVAL_S)")
    ] = None,
    data: DataOption = None,
) -> None:
    """Re-send jobs without progress for a while, once or every interval until Ctrl-C or SIGTERM."""
    import signal
    from contextlib import suppress

    from services.dataset.store import open_store
    from workers.app import create_celery
    from workers.reconcile import Reconciler, requeue_stale

    settings = settings_for(data)
    given = (("requeue_after_s", requeue_after), ("reconcile_interval_s", interval))
    settings = settings.model_copy(update={k: v for k, v in given if v is not None})
    try:
        celery = create_celery(settings)
        if once:
            with open_store(settings) as store:
                ids = requeue_stale(store, celery, settings.requeue_after_s)
            err_console.print(f"retamp: re-sent {len(ids)} job(s) without progress for {settings.requeue_after_s} s")
            for job_id in ids:
                typer.echo(job_id)
            return
        signal.signal(signal.SIGTERM, signal.default_int_handler)
        reconciler = Reconciler(settings, celery)
        err_console.print(f"retamp: every {settings.reconcile_interval_s} s, re-sending jobs without progress for "
                          f"{settings.requeue_after_s} s")
        with suppress(KeyboardInterrupt):
            reconciler.run()
    except Exception as exc:
        handle_errors(exc)
