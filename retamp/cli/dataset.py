"""``retamp dataset``: list, show, stats, export and verify the stored dataset."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from retamp.cli.common import DataOption, fail, handle_errors, print_json, settings_for
from schemas import FAMILIES

app = typer.Typer(help="Query, export and verify the stored dataset.", no_args_is_help=True)


@app.command("list")
def list_cmd(
    family: Annotated[str | None, typer.Option(help=f"one of {', '.join(FAMILIES)}")] = None,
    robots: Annotated[int | None, typer.Option(min=1)] = None,
    objects: Annotated[int | None, typer.Option(min=1)] = None,
    makespan_min: Annotated[int | None, typer.Option(min=0)] = None,
    makespan_max: Annotated[int | None, typer.Option(min=0)] = None,
    status: Annotated[str | None, typer.Option(help="success | failed | aborted | infeasible")] = None,
    parent: Annotated[str | None, typer.Option(help="plans re-planned from this plan id")] = None,
    limit: Annotated[int, typer.Option(min=1, max=1000)] = 50,
    offset: Annotated[int, typer.Option(min=0)] = 0,
    data: DataOption = None,
) -> None:
    """List plans (JSON), newest last, with filters and paging."""
    from schemas.records import PlanFilter
    from services.dataset.store import open_store

    try:
        filters = PlanFilter.model_validate(
            {
                "family": family, "n_robots": robots, "n_objects": objects, "makespan_min": makespan_min,
                "makespan_max": makespan_max, "status": status, "parent_plan_id": parent,
            }
        )
        with open_store(settings_for(data)) as store:
            rows = store.list_plans(filters, limit=limit, offset=offset)
            total = store.count_plans(filters)
    except Exception as exc:
        handle_errors(exc)
    print_json({"total": total, "offset": offset, "plans": [json.loads(r.model_dump_json()) for r in rows]})


@app.command("show")
def show_cmd(plan_id: Annotated[str, typer.Argument(help="plan id")], data: DataOption = None) -> None:
    """Show one plan: its record, configuration and timed actions."""
    from services.dataset.store import open_store

    try:
        with open_store(settings_for(data)) as store:
            record = store.get_plan(plan_id)
            config = store.get_configuration(record.configuration_id)
            plan = store.read_plan(plan_id) if record.file else None
    except Exception as exc:
        handle_errors(exc)
    print_json(
        {
            "plan": json.loads(record.model_dump_json()),
            "configuration": json.loads(config.model_dump_json()),
            "actions": None if plan is None else json.loads(plan.model_dump_json()),
        }
    )


@app.command("stats")
def stats_cmd(
    json_out: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="write makespan histograms (PNG) here")] = None,
    data: DataOption = None,
) -> None:
    """Counts and makespan distributions per family, originals and re-plans, full plans."""
    from services.dataset.store import open_store

    try:
        with open_store(settings_for(data)) as store:
            stats = store.stats()
            makespans = _makespans(store) if plot is not None else {}
    except Exception as exc:
        handle_errors(exc)
    if plot is not None:
        from services.dataset.plots import makespan_histograms

        files = makespan_histograms(makespans, plot)
    else:
        files = []
    if json_out:
        out = json.loads(stats.model_dump_json())
        out["plots"] = [str(f) for f in files]
        print_json(out)
        return
    typer.echo(stats.model_dump_json(indent=2))
    for f in files:
        typer.echo(f"plot: {f}")


def _makespans(store: object) -> dict[str, dict[str, list[int]]]:
    from schemas.records import PlanFilter

    out: dict[str, dict[str, list[int]]] = {}
    offset = 0
    while True:
        rows = store.list_plans(PlanFilter(status="success"), limit=1000, offset=offset)  # type: ignore[attr-defined]
        if not rows:
            return out
        for r in rows:
            per = out.setdefault(r.family, {"original": [], "replan": [], "full": []})
            per["replan" if r.parent_plan_id else "original"].append(r.makespan)
            if r.parent_plan_id and r.full_makespan is not None:
                per["full"].append(r.full_makespan)
        offset += len(rows)


@app.command("export")
def export_cmd(
    plan_id: Annotated[str, typer.Argument(help="plan id")],
    tapas: Annotated[Path, typer.Option("--tapas", help="folder to write the seven TAPAS elements into")],
    data: DataOption = None,
) -> None:
    """Export one plan in the TAPAS / thesis layout (obj_file, robot_file, metadata, plan, scene, sequence,
    trajectory)."""
    from services.dataset.store import open_store

    try:
        with open_store(settings_for(data)) as store:
            out = store.export_tapas(plan_id, tapas)
    except Exception as exc:
        handle_errors(exc)
    typer.echo(str(out))


@app.command("verify")
def verify_cmd(
    deep: Annotated[bool, typer.Option(help="also re-read every trajectory")] = False,
    data: DataOption = None,
) -> None:
    """Recompute hashes and row counts, report orphans and missing files, sweep temporary files."""
    from services.dataset.store import open_store

    try:
        with open_store(settings_for(data)) as store:
            report = store.verify(deep=deep)
    except Exception as exc:
        handle_errors(exc)
    print_json(json.loads(report.model_dump_json()))
    if not report.ok:
        fail(f"{len(report.problems)} problem(s) found")
