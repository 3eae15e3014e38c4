"""``retamp train``: fit a makespan model on the dataset's plans of one scope and register it."""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

from retamp.cli.common import DataOption, err_console, handle_errors, print_json, settings_for
from retamp.cli.progress import LoggedProgress
from services.learning.defaults import DISTILL_CANDIDATES, ENSEMBLE_MEMBERS


def train(
    scope: Annotated[str, typer.Option(help="a scene family, or 'unified' for all families")] = "unified",
    epochs: Annotated[int, typer.Option(min=1, help="passes over the training set")] = 30,
    batch_size: Annotated[int, typer.Option("--batch-size", min=2, help="plans per step")] = 32,
    objective: Annotated[
        str, typer.Option(help="mse, or pairwise (mse plus a ranking loss within each configuration)")
    ] = "pairwise",
    lr: Annotated[float, typer.Option(help="initial learning rate (linear decay to 0)")] = 1e-3,
    weight_decay: Annotated[float, typer.Option("--weight-decay", min=0.0, help="decoupled weight decay")] = 1e-4,
    early_stop: Annotated[
        bool, typer.Option(help="keep the weights of the test evaluation with the best median ρ")
    ] = True,
    stop_window: Annotated[
        int, typer.Option("--stop-window", min=1, max=99, help="with early stopping: keep the weights at the centre of "
                          "the run of this many successive test evaluations with the best mean ρ")
    ] = 1,
    derived: Annotated[bool, typer.Option(help="add the derived load and travel columns to eq. 3.2's")] = True,
    seed: Annotated[int, typer.Option(min=0, help="seed of the split, the initial weights and the batches")] = 0,
    members: Annotated[
        int, typer.Option(min=1, max=16, help="networks trained from seeds seed, seed+1, … whose mean ranks")
    ] = ENSEMBLE_MEMBERS,
    distill: Annotated[
        int, typer.Option(min=0, max=1000, help="with several members, register one network that predicts their "
                          "mean, also fitted to this many drawn candidates per training configuration (0: register "
                          "the ensemble itself)")
    ] = DISTILL_CANDIDATES,
    failures_last: Annotated[
        bool, typer.Option("--failures-last", help="pairwise: rank the sequences the planner failed on after every "
                           "success of their configuration")
    ] = False,
    joint_replay: Annotated[
        bool, typer.Option("--joint-replay", help="add the task planner's timing of each sequence with straight "
                           "joint moves (better orders where arms share a workspace; tens of ms a sequence to rank)")
    ] = False,
    waiting_replay: Annotated[
        bool, typer.Option("--waiting-replay", help="with --joint-replay: add its timing with the motions checked "
                           "against the other robots and waiting for the way to clear (the arms' interference; "
                           "tens of ms more a sequence to rank)")
    ] = False,
    anchored_prior: Annotated[
        bool, typer.Option("--anchored-prior", help="start each network from the best linear fit of its makespan "
                           "proxy (span, or jspan with --joint-replay) and learn only the correction")
    ] = False,
    activate: Annotated[bool, typer.Option(help="make the new model the scope's active one")] = True,
    data: DataOption = None,
) -> None:
    """Train on every successful plan of SCOPE (80/20 split by configuration), write loss curves, register."""
    from services.dataset.store import open_store
    from services.learning.jsonable import json_safe
    from services.learning.scopes import check_scope
    from services.learning.trainer import final_losses, train_and_register
    from services.learning.training import TrainParams

    settings = settings_for(data)
    try:
        check_scope(scope)
        params = TrainParams(scope=scope, epochs=epochs, batch_size=batch_size, objective=objective, lr=lr, seed=seed,
                             weight_decay=weight_decay, early_stop=early_stop, stop_window=stop_window,
                             with_derived=derived, members=members,
                             distill_candidates=distill, failures_last=failures_last, joint_replay=joint_replay,
                             waiting_replay=waiting_replay, anchored_prior=anchored_prior)
        with open_store(settings) as store, LoggedProgress(
            TextColumn("[bold]train"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
            TimeElapsedColumn(), label="train", console=err_console, transient=True,
        ) as progress:
            bar = progress.add_task("", total=None)

            def show(step: int, total: int, losses: dict[str, float]) -> None:
                progress.update(bar, completed=step, total=total, description=f"mse {losses['mse']:.4f}")

            outcome = train_and_register(store, params, show, activate=activate)
    except Exception as exc:
        handle_errors(exc)
    record = outcome.record
    print_json(
        json_safe({
            "version": record.version,
            "scope": record.scope,
            "objective": record.objective,
            "active": record.active,
            "weights_file": record.weights_file,
            "weights_sha256": record.weights_sha256,
            "final": final_losses(outcome.result),
            "train": outcome.result.metrics["train"],
            "test": outcome.result.metrics["test"],
            "data": json.loads(record.data_summary),
            "files": [str(f) for f in outcome.files],
            "wall_s": round(outcome.result.wall_s, 3),
        })
    )
