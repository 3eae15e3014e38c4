"""``retamp candidates``: ranking training data — many planned candidate sequences per configuration."""

from __future__ import annotations

from dataclasses import asdict
from typing import Annotated

import typer
from rich.progress import BarColumn, MofNCompleteColumn, TaskID, TextColumn, TimeElapsedColumn

from retamp.cli.common import DataOption, err_console, handle_errors, print_json, settings_for
from retamp.cli.progress import LoggedProgress


def candidates(
    family: Annotated[list[str], typer.Option(help="a scene family; repeat for several (one process compiles once)")],
    configs: Annotated[int, typer.Option(help="configurations to sample per family")],
    per_config: Annotated[int, typer.Option("--candidates", help="candidate sequences planned per configuration")] = 30,
    seed: Annotated[int, typer.Option(help="seed of the scenes and of the candidate draw, in [0, 1000)")] = 0,
    sequence_budget_s: Annotated[
        float, typer.Option("--sequence-budget-s", help="time limit of one candidate; over it, stored as aborted")
    ] = 5.0,
    max_wall_s: Annotated[
        float | None, typer.Option("--max-wall-s", help="start no configuration after this many seconds, per family")
    ] = None,
    data: DataOption = None,
) -> None:
    """Sample configurations of each FAMILY and plan up to N drawn candidates of each, storing every attempt
    (failures too). A re-run with the same arguments resumes where the last one stopped. Prints a JSON
    summary per family."""
    from services.dataset.store import open_store
    from services.learning.candidate_data import CandidateDataParams, build

    settings = settings_for(data)
    summaries = []
    try:
        all_params = [
            CandidateDataParams(f, configs, per_config, seed, sequence_budget_s, max_wall_s=max_wall_s) for f in family
        ]
        with open_store(settings) as store, LoggedProgress(
            TextColumn("[bold]{task.fields[family]}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.description}"), TimeElapsedColumn(), label="candidates", console=err_console,
        ) as progress:
            for params in all_params:
                bar = progress.add_task("", total=params.configs, family=params.family)

                def show(done: int, total: int, detail: str, bar: TaskID = bar) -> None:
                    progress.update(bar, completed=done, total=total, description=detail)

                summary = build(store, params, show)
                summaries.append({"family": params.family, **asdict(summary)})
    except Exception as exc:
        handle_errors(exc)
    print_json({"families": summaries})
