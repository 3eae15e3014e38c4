"""``retamp evaluate``: the predicted / original / random order experiment on held-out configurations."""

from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from retamp.cli.common import DataOption, err_console, handle_errors, print_json, settings_for
from retamp.cli.progress import LoggedProgress


def evaluate(
    family: Annotated[str, typer.Option(help="scene family of the held-out configurations")],
    out: Annotated[Path, typer.Option(help="folder for the figures, summary.json, report.md and outcomes.json")],
    configs: Annotated[int, typer.Option(min=1, help="held-out configurations")] = 5,
    candidates: Annotated[int, typer.Option(min=2, max=1000, help="candidate sequences per configuration")] = 100,
    repeats: Annotated[int, typer.Option(min=1, max=100, help="times every candidate is planned")] = 10,
    model: Annotated[
        list[str] | None, typer.Option(help="model versions to compare (default: the active family and unified models)")
    ] = None,
    sequence_budget_s: Annotated[float, typer.Option("--sequence-budget-s", help="limit per planned sequence")] = 5.0,
    seed: Annotated[int, typer.Option(min=0, help="seed of the held-out scenes, candidates and random orders")] = 0,
    min_valid: Annotated[
        int, typer.Option(min=0, help="replace a configuration whose first repeat plans fewer candidates validly")
    ] = 5,
    workers: Annotated[
        int, typer.Option(min=1, max=64, help="processes planning configurations side by side (at most the free "
                          "cores: each attempt's compute time is measured on one core)")
    ] = 1,
    replay: Annotated[
        list[Path] | None, typer.Option(help="rank the attempts of an earlier evaluation (its --out folder) with the "
                                "given models instead of planning; its parameters replace the planning options. "
                                "Give it again to report several evaluations planned alike as one set")
    ] = None,
    baselines_only: Annotated[
        bool, typer.Option(help="rank by the untrained baselines alone, with no model: when planning, for models "
                          "to rank the attempts later with --replay; with --replay, to report earlier evaluations "
                          "without a model")
    ] = False,
    data: DataOption = None,
) -> None:
    """Plan held-out candidates in predicted, original and random order; ρ, τ, regret and time-to-best.

    With --replay, nothing is planned: the earlier evaluations' attempts are ranked by the models (with
    --baselines-only, by the baselines alone)."""
    from retamp.errors import InvalidInputError
    from services.dataset.store import open_store
    from services.learning import eval_outcomes, eval_report, registry
    from services.learning.baseline import BASELINES
    from services.learning.errors import NoActiveModelError
    from services.learning.eval_checkpoint import Checkpoint
    from services.learning.evaluation import (
        ORACLE,
        EvalParams,
        run,
        summarise,
        summarise_baseline,
        training_facts,
    )
    from services.learning.jsonable import json_safe

    settings = settings_for(data)
    started = time.perf_counter()
    # SIGTERM unwinds like Ctrl-C, so the planning processes of --workers are stopped with this one
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        params = EvalParams(family=family, configs=configs, candidates=candidates, repeats=repeats, seed=seed,
                            sequence_budget_s=sequence_budget_s, min_valid=min_valid, workers=workers)
        docs = [(folder, eval_outcomes.read(folder)) for folder in replay or []]
        for folder, doc in docs:
            if doc["params"].get("family") != family:
                raise InvalidInputError(f"{folder} holds a {doc['params'].get('family')!r} evaluation, not {family!r}")
        replayed = eval_outcomes.merge(docs) if docs else None
        with open_store(settings) as store:
            if baselines_only:
                if model:
                    raise InvalidInputError("--baselines-only ranks with no model: give it no --model")
                models = []
            elif model:
                models = [registry.get(store, v) for v in model]
            else:
                models = []
                for scope in (family, "unified"):
                    try:
                        models.append(registry.active(store, scope))
                    except NoActiveModelError:
                        continue
            training = {m.version: training_facts(store, m) for m in models}
            with LoggedProgress(
                TextColumn("[bold]evaluate"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
                TimeElapsedColumn(), TimeRemainingColumn(), label="evaluate", console=err_console, transient=True,
            ) as progress:
                bar = progress.add_task("", total=None)

                def show(done: int, total: int, detail: str) -> None:
                    progress.update(bar, completed=done, total=total, description=detail)

                checkpoint = None
                if replayed is not None:
                    params, evaluation = eval_outcomes.replay(store, replayed, models, baselines_only)
                else:
                    checkpoint = Checkpoint.open(out, params)
                    if checkpoint.stored:
                        err_console.print(f"going on with the partial evaluation in {checkpoint.path} "
                                          f"({checkpoint.stored} configurations planned)")
                    evaluation = run(store, params, models, show, baselines_only, checkpoint)
            summaries = summarise(evaluation.runs, models)
            elapsed = time.perf_counter() - started + (0.0 if checkpoint is None else checkpoint.previous_wall_s)
            wall_s, replay_s = (elapsed, None) if replayed is None else (float(replayed.get("wall_s", 0.0)), elapsed)
            files = eval_report.write(out, params, evaluation, summaries, training, wall_s, replay_s,
                                      None if replayed is None else replayed.get("sources"))
            if checkpoint is not None:
                checkpoint.remove()
    except Exception as exc:
        handle_errors(exc)
    print_json(json_safe({
        "family": family,
        "skipped_configurations": len(evaluation.skipped),
        "models": {s.version: {"objective": s.objective, **s.medians()} for s in summaries},
        **{b.key: summarise_baseline(evaluation.runs, b.name).medians() for b in BASELINES},
        "oracle": summarise_baseline(evaluation.runs, ORACLE).medians(),
        "goals": eval_report.goals(summaries),
        "files": [str(f) for f in files],
    }))
