"""``retamp generate``: the pipeline on the embedded default (SQLite index, local Parquet folder)."""

from __future__ import annotations

from dataclasses import asdict
from typing import Annotated

import typer
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

from retamp.cli.common import DataOption, err_console, handle_errors, print_json, settings_for
from retamp.cli.progress import LoggedProgress
from schemas import FAMILIES


def generate(
    family: Annotated[str, typer.Option(help=f"scene family: {', '.join(FAMILIES)}")],
    configs: Annotated[int, typer.Option(min=1, help="configurations to sample")] = 1,
    drops: Annotated[int, typer.Option(min=0, help="dropping steps per plan")] = 1,
    plans: Annotated[int, typer.Option(min=1, help="plans (different sequences) per configuration")] = 10,
    depth: Annotated[int, typer.Option(min=0, max=5, help="levels of drops on re-plans")] = 1,
    seed: Annotated[int, typer.Option(min=0, help="seed of the whole job")] = 0,
    budget_s: Annotated[float, typer.Option("--budget-s", help="search budget per configuration (s)")] = 10.0,
    robots: Annotated[int | None, typer.Option(help="robots per scene (default: the family's range)")] = None,
    objects: Annotated[int | None, typer.Option(help="objects per scene (default: the family's range)")] = None,
    data: DataOption = None,
) -> None:
    """Sample configurations, plan them, drop objects, re-plan and store everything; resumable."""
    from services.dataset.store import open_store
    from services.pipeline.generate import GenerateParams, planned_units
    from services.pipeline.generate import Progress as Step
    from services.pipeline.generate import generate as run

    settings = settings_for(data)
    try:
        params = GenerateParams(
            family=family, configs=configs, drops=drops, plans=plans, depth=depth, seed=seed,
            budget_s=budget_s, robots=robots, objects=objects,
        )
        with open_store(settings) as store, LoggedProgress(
            TextColumn("[bold]generate"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
            TimeElapsedColumn(), label="generate", console=err_console, transient=True,
        ) as progress:
            bar = progress.add_task("", total=planned_units(params))

            def show(step: Step) -> None:
                progress.update(bar, completed=step.done, description=step.detail)

            summary = run(params, store, show)
    except Exception as exc:
        handle_errors(exc)
    out = asdict(summary)
    out["data"] = str(settings.data)
    for key in ("planning_s", "simulation_s", "storage_s", "wall_s"):
        out[key] = round(out[key], 3)
    print_json(out)
